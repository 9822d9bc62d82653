//! `graspcue urdf`: the generated URDF, written, printed or checked.

use crate::{ChecksFailed, UsageError};
use anyhow::{Context, Result};
use std::path::PathBuf;

pub(crate) fn run(out: Option<PathBuf>, check: bool, meshes: Option<&str>) -> Result<()> {
    let text = crate::viz::urdf_text(meshes)?;
    match (out, check) {
        (Some(path), true) => {
            let existing = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            if existing != text {
                return Err(ChecksFailed(format!(
                    "{} differs from the generated URDF; run `graspcue urdf --out {}`",
                    path.display(),
                    path.display()
                ))
                .into());
            }
            println!("{} is up to date", path.display());
            Ok(())
        }
        (None, true) => Err(UsageError("--check needs --out PATH".into()).into()),
        (Some(path), false) => {
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
        }
        (None, false) => {
            print!("{text}");
            Ok(())
        }
    }
}
