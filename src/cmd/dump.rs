//! `graspcue dump`: the canonical text dump of a log; exit 3 if it is damaged.

use crate::ChecksFailed;
use anyhow::Result;
use std::io::Write;
use std::path::Path;

pub(crate) fn run(file: &Path) -> Result<()> {
    let stdout = std::io::stdout();
    let mut lock = std::io::BufWriter::new(stdout.lock());
    let damage = graspcue_log::dump::dump(file, &mut lock)?;
    lock.flush()?;
    if !damage.is_empty() {
        eprintln!("{}: damaged: {damage}", file.display());
        return Err(ChecksFailed(format!("{} is damaged", file.display())).into());
    }
    Ok(())
}
