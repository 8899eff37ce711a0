//! Writes a simulated hand-held session as a continuous log CSV `t,ax,ay,az`, to try
//! `calibrate --log` on: random poses held still, shaken moves between them.
//!
//! ```text
//! cargo run --release --example make_log -- --out log.csv [--poses 30] [--seed 1]
//! ```

use clap::Parser;
use examples::write_log_csv;

#[derive(Debug, Parser)]
struct Args {
    /// Output file.
    #[arg(long)]
    out: String,
    /// Number of still poses.
    #[arg(long, default_value_t = 30)]
    poses: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let truth = write_log_csv(&a.out, a.poses, a.seed)?;
    println!(
        "wrote {} ({} poses); true bias {:?} g",
        a.out,
        a.poses,
        truth.bias().as_slice()
    );
    println!("true K:{}", truth.matrix());
    Ok(())
}
