//! Measures each kernel's worst error against the f64 reference by degree range and step count
//! on the local adapter: the table in README's "Measured error bounds".
//!
//! `cargo run --release --example error_table`

use casteljau::eval::error_scale;
use casteljau::gpu::{GpuContext, UniformEngine};
use casteljau::validate::random::{random_segments, RandomSpec};
use casteljau::{evaluate_cpu, Curve, Method, Request};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let ctx = GpuContext::headless()?;
    println!("adapter: {}", ctx.describe());
    let engine = UniformEngine::new(&ctx.device)?;
    let ranges = [(1, 3), (4, 7), (8, 15), (16, 31)];
    println!("| method | samples | degree 1–3 | 4–7 | 8–15 | 16–31 |\n|---|---|---|---|---|---|");
    let mut spec = RandomSpec::default();
    spec.count = 2000;
    spec.seed = 42;
    let segs = random_segments(&spec);
    for samples in [9u32, 33, 129, 513] {
        let reference = evaluate_cpu(&segs, &Request::uniform(samples))?;
        for method in Method::ALL {
            let got = engine.evaluate(
                &ctx.device,
                &ctx.queue,
                &segs,
                &Request::uniform(samples).method(method),
            )?;
            let mut worst = [0.0f64; 4];
            for ((s, g), w) in segs.iter().zip(&got.segments).zip(&reference.segments) {
                let e = g
                    .points
                    .iter()
                    .zip(&w.points)
                    .map(|(a, b)| (*a - *b).length())
                    .fold(0.0, f64::max)
                    / error_scale(s);
                let r = ranges
                    .iter()
                    .position(|(lo, hi)| (*lo..=*hi).contains(&s.degree()))
                    .unwrap();
                worst[r] = worst[r].max(e);
            }
            println!(
                "| {} | {samples} | {:.1e} | {:.1e} | {:.1e} | {:.1e} |",
                method.name(),
                worst[0],
                worst[1],
                worst[2],
                worst[3]
            );
        }
    }
    Ok(())
}
