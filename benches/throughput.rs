//! Criterion harness over the rows of `casteljau bench`, on the same inputs
//! ([`casteljau::validate::bench::bench_segments`]: 10 000 pixel-scale random cubics, 64 samples per
//! segment or tolerance 0.25) and the same peer adapters. `cargo bench --bench throughput`.
//! For one table with η and GPU timestamps, run `casteljau bench`.
#![allow(missing_docs)] // criterion's macros generate undocumented functions

use casteljau::gpu::{AdaptiveEngine, GpuContext, UniformEngine, UniformFrame};
use casteljau::tolerance::{flatten_cpu, FlattenOptions};
use casteljau::validate::bench::{bench_segments, kurbo_flatten, lyon_flatten};
use casteljau::validate::evaluate_cpu_parallel;
use casteljau::{evaluate_cpu, Request};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const COUNT: usize = 10_000;
const SAMPLES: u32 = 64;
const TOLERANCE: f64 = 0.25;

fn wait(ctx: &GpuContext) {
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("device poll");
}

fn uniform(c: &mut Criterion) {
    let segs = bench_segments(COUNT, 3, 0.0, 0.0, 1);
    let request = Request::uniform(SAMPLES);
    let mut g = c.benchmark_group("uniform cubics, 64 samples");
    g.throughput(Throughput::Elements(COUNT as u64));
    g.sample_size(10);
    if let Ok(ctx) = GpuContext::headless() {
        let engine = UniformEngine::new(&ctx.device).expect("pipelines");
        let mut frame = UniformFrame::new();
        g.bench_function("gpu de Casteljau (prepare, record, submit, wait)", |b| {
            b.iter(|| {
                engine
                    .prepare(&ctx.device, &ctx.queue, &mut frame, &segs, &request)
                    .expect("prepared");
                let mut e = ctx.device.create_command_encoder(&Default::default());
                engine.record(&mut e, &frame);
                ctx.queue.submit([e.finish()]);
                wait(&ctx);
            })
        });
        g.bench_function("gpu trivial write kernel", |b| {
            b.iter(|| {
                engine.prepare_fill(&ctx.device, &ctx.queue, &mut frame, COUNT as u32 * SAMPLES);
                let mut e = ctx.device.create_command_encoder(&Default::default());
                engine.record(&mut e, &frame);
                ctx.queue.submit([e.finish()]);
                wait(&ctx);
            })
        });
    }
    g.bench_function("f64 reference, 1 thread", |b| {
        b.iter(|| evaluate_cpu(&segs, &request).expect("valid"))
    });
    g.bench_function("f64 reference, all threads", |b| {
        b.iter(|| evaluate_cpu_parallel(&segs, &request).expect("valid"))
    });
    g.finish();
}

fn adaptive(c: &mut Criterion) {
    let segs = bench_segments(COUNT, 3, 0.0, 0.0, 1);
    let options = FlattenOptions::tolerance(TOLERANCE);
    let mut g = c.benchmark_group("adaptive cubics, tolerance 0.25");
    g.throughput(Throughput::Elements(COUNT as u64));
    g.sample_size(10);
    if let Ok(ctx) = GpuContext::headless() {
        let engine = AdaptiveEngine::new(&ctx.device).expect("pipelines");
        g.bench_function("gpu casteljau (with read-back)", |b| {
            b.iter(|| {
                engine
                    .flatten(&ctx.device, &ctx.queue, &segs, &options)
                    .expect("flattened")
            })
        });
    }
    g.bench_function("casteljau f64, 1 thread", |b| {
        b.iter(|| flatten_cpu(&segs, &options).expect("flattened"))
    });
    g.bench_function("kurbo::flatten", |b| {
        b.iter(|| {
            segs.iter()
                .map(|s| kurbo_flatten(s, TOLERANCE).map_or(0, |p| p.len()))
                .sum::<usize>()
        })
    });
    g.bench_function("lyon_geom", |b| {
        b.iter(|| {
            segs.iter()
                .map(|s| lyon_flatten(s, TOLERANCE).map_or(0, |p| p.len()))
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, uniform, adaptive);
criterion_main!(benches);
