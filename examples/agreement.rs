//! Measures the CPU reference's agreement between its evaluation methods and with kurbo.
//! `cargo run --release --example agreement`
use casteljau::validate::random::{random_segments, RandomSpec};
use casteljau::{Curve, Segment};
use kurbo::{ParamCurve, ParamCurveArclen, ParamCurveDeriv};
fn main() {
    let mut s = RandomSpec::default();
    s.count = 20_000;
    let segs = random_segments(&s);
    let (mut dh, mut df) = (0.0f64, 0.0f64);
    for seg in &segs {
        let scale = casteljau::eval::error_scale(seg);
        let (t0, t1) = seg.interval();
        for i in 0..=16 {
            let t = t0 + (t1 - t0) * i as f64 / 16.0;
            dh = dh
                .max((seg.eval_with(t, casteljau::Method::Horner) - seg.eval(t)).length() / scale);
        }
        if seg.degree() <= 7 {
            let f = seg.eval_forward(64, 8);
            for (i, p) in f.iter().enumerate() {
                df = df.max((*p - seg.eval(t0 + (t1 - t0) * i as f64 / 64.0)).length() / scale);
            }
        }
    }
    println!("f64 Horner vs de Casteljau, degrees 1-31, 20000 curves: {dh:.2e} relative");
    println!("f64 forward (64 steps, chunk 8) vs de Casteljau, degrees 1-7: {df:.2e} relative");
    let mut rng = casteljau::validate::random::Rng::new(3);
    let (mut e, mut d, mut a) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..20_000 {
        let p: Vec<glam::DVec2> = (0..4)
            .map(|_| glam::DVec2::new(rng.range(-100.0, 100.0), rng.range(-100.0, 100.0)))
            .collect();
        let c = casteljau::BezierCurve::new_2d(&p).unwrap();
        let k = kurbo::CubicBez::new(
            (p[0].x, p[0].y),
            (p[1].x, p[1].y),
            (p[2].x, p[2].y),
            (p[3].x, p[3].y),
        );
        let seg = Segment::Polynomial(c.clone());
        let scale = casteljau::eval::error_scale(&seg);
        for i in 0..=16 {
            let t = i as f64 / 16.0;
            let (x, y) = (c.eval(t), k.eval(t));
            e = e.max(((x.x - y.x).hypot(x.y - y.y)) / scale);
            let (x, y) = (c.deriv_at(t, 1), k.deriv().eval(t));
            d = d.max(((x.x - y.x).hypot(x.y - y.y)) / (scale * 3.0));
        }
        let l = casteljau::arclen::arc_length(&c, 1e-12 * scale).unwrap();
        let kl = k.arclen(1e-12 * scale);
        a = a.max((l - kl).abs() / l);
    }
    println!("vs kurbo, 20000 random cubics: eval {e:.2e}, derivative {d:.2e}, arc length {a:.2e} (relative)");
}
