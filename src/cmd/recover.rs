//! `graspcue recover`: a damaged log rewritten as a valid one.

use anyhow::Result;
use std::path::Path;

pub(crate) fn run(input: &Path, output: &Path) -> Result<()> {
    let damage = graspcue_log::mcap_read::recover(input, output)?;
    if damage.is_empty() {
        println!(
            "{}: no damage; {} is a clean copy",
            input.display(),
            output.display()
        );
    } else {
        println!(
            "{}: recovered into {}; {damage}",
            input.display(),
            output.display()
        );
    }
    Ok(())
}
