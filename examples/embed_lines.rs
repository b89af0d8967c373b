//! Embedding casteljau in a renderer: the renderer's own device and queue, compute work recorded
//! into its command encoder, and the output positions buffer drawn directly as line strips by a
//! render pipeline into an offscreen texture — no vertex read-back — then saved as a PNG.
//!
//! `cargo run --example embed_lines -- out.png`

use casteljau::gpu::{GpuContext, UniformEngine, UniformFrame};
use casteljau::raster::LineRenderer;
use casteljau::validate::random::{random_segments, RandomSpec};
use casteljau::{arc, Request, Segment};
use glam::DVec2;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "embed_lines.png".into());
    // Stands in for the renderer's device: any wgpu::Device and wgpu::Queue work.
    let ctx = GpuContext::headless()?;
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = UniformEngine::new(device)?;
    let renderer = LineRenderer::new(device);

    let mut spec = RandomSpec::default();
    spec.count = 40;
    spec.max_degree = 5;
    spec.rational = 0.3;
    spec.three_d = 0.0;
    let mut segments = random_segments(&spec);
    segments.extend(
        arc::arc(DVec2::ZERO, 120.0, 0.0, 2.0 * std::f64::consts::PI)?
            .into_iter()
            .map(Segment::from),
    );

    // Compute recorded into the renderer's encoder; the buffers stay on the GPU.
    let mut gpu = UniformFrame::new();
    engine.prepare(device, queue, &mut gpu, &segments, &Request::uniform(64))?;
    let mut encoder = device.create_command_encoder(&Default::default());
    engine.record(&mut encoder, &gpu);
    queue.submit([encoder.finish()]);
    let img = renderer.draw(
        device,
        queue,
        &[(&gpu, [0.1, 0.2, 0.6, 1.0])],
        [-130.0, -130.0, 130.0, 130.0],
        800,
        800,
    )?;
    img.save(&out)?;
    println!(
        "{}: {} segments drawn from the GPU vertex buffer into {out}",
        ctx.describe(),
        segments.len()
    );
    Ok(())
}
