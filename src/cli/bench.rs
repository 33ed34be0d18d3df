//! `inbetween bench`.

use clap::Args;

#[derive(Debug, Args)]
pub struct BenchArgs {}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let _ = args;
    anyhow::bail!("not built yet")
}
