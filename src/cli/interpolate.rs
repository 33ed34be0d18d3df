//! `inbetween interpolate`.

use clap::Args;

#[derive(Debug, Args)]
pub struct InterpolateArgs {}

pub fn run(args: &InterpolateArgs) -> anyhow::Result<()> {
    let _ = args;
    anyhow::bail!("not built yet")
}
