//! Writes a simulated hand-held session as a continuous log, to try `calibrate --log` on.
//!
//! ```text
//! cargo run --release --example make_log -- --out log.csv [--poses 30] [--seed 1]
//! cargo run --release --example make_log -- --out consumer.csv --style consumer [--seed 1]
//! ```
//! - `random` (default): `t,ax,ay,az` in g, `--poses` random poses held 3 s, 2 mg noise.
//! - `consumer`: a typical consumer session as another tool records it: an MPU-6050 class
//!   sensor in raw counts (4 mg noise, 100 Hz), a 36 s still start, then nine poses held
//!   2 s (each axis up and down, tilts in the x-z and y-z planes, placed by hand to 2 deg),
//!   written with metadata lines, `ax,ay,az,gx,gy,gz` columns and no time column: read it
//!   with `calibrate --log consumer.csv --rate 100`.

use clap::Parser;
use examples::write_log_csv;

#[derive(Debug, Parser)]
#[command(name = "make_log", version)]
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
    /// Session style: random or consumer.
    #[arg(long, default_value = "random")]
    style: String,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let truth = match a.style.as_str() {
        "random" => write_log_csv(&a.out, a.poses, a.seed)?,
        "consumer" => examples::write_consumer_log(&a.out, a.seed)?,
        other => return Err(format!("--style {other}: expected random or consumer").into()),
    };
    println!(
        "wrote {} ({} style); true bias {:?} (units of the log)",
        a.out,
        a.style,
        truth.bias().as_slice()
    );
    println!("true K:{}", truth.matrix());
    Ok(())
}
