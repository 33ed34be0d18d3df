//! `inbetween convert`.

use clap::Args;

#[derive(Debug, Args)]
pub struct ConvertArgs {}

pub fn run(args: &ConvertArgs) -> anyhow::Result<()> {
    let _ = args;
    anyhow::bail!("not built yet")
}
