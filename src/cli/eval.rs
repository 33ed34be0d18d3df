//! `inbetween eval`.

use clap::Args;

#[derive(Debug, Args)]
pub struct EvalArgs {}

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let _ = args;
    anyhow::bail!("not built yet")
}
