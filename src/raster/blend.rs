//! Blend modes of `mix-blend-mode` (W3C Compositing and Blending Level 1): the blend function
//! B(Cb, Cs) of each mode on unpremultiplied colours, and the composite of a layer over its
//! backdrop with it. CPU twin of `composite_blend` in `shaders/composite.wgsl`.

/// How a group's layer mixes with what lies below it (the W3C modes; `Normal` is plain "over").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BlendMode {
    /// Source over.
    #[default]
    Normal,
    /// Cb·Cs.
    Multiply,
    /// Cb + Cs − Cb·Cs.
    Screen,
    /// Hard light with the layers swapped.
    Overlay,
    /// min(Cb, Cs).
    Darken,
    /// max(Cb, Cs).
    Lighten,
    /// Cb / (1 − Cs), at most 1.
    ColorDodge,
    /// 1 − (1 − Cb)/Cs, at least 0.
    ColorBurn,
    /// Multiply or screen by the source.
    HardLight,
    /// The soft-light formula of the specification.
    SoftLight,
    /// |Cb − Cs|.
    Difference,
    /// Cb + Cs − 2·Cb·Cs.
    Exclusion,
    /// The source's hue with the backdrop's saturation and luminosity.
    Hue,
    /// The source's saturation with the backdrop's hue and luminosity.
    Saturation,
    /// The source's hue and saturation with the backdrop's luminosity.
    Color,
    /// The source's luminosity with the backdrop's hue and saturation.
    Luminosity,
    /// `plus-lighter`: the sum of the premultiplied colours, at most 1.
    PlusLighter,
}

impl BlendMode {
    /// The index `shaders/composite.wgsl` takes (`BLEND_*` there).
    pub(crate) fn index(self) -> u32 {
        self as u32
    }
}

/// One channel of a separable mode.
fn separable(mode: BlendMode, cb: f32, cs: f32) -> f32 {
    let multiply = |a: f32, b: f32| a * b;
    let screen = |a: f32, b: f32| a + b - a * b;
    let hard_light = |cb: f32, cs: f32| {
        if cs <= 0.5 {
            multiply(cb, 2.0 * cs)
        } else {
            screen(cb, 2.0 * cs - 1.0)
        }
    };
    match mode {
        BlendMode::Normal => cs,
        BlendMode::Multiply => multiply(cb, cs),
        BlendMode::Screen => screen(cb, cs),
        BlendMode::Overlay => hard_light(cs, cb),
        BlendMode::Darken => cb.min(cs),
        BlendMode::Lighten => cb.max(cs),
        BlendMode::ColorDodge => {
            if cb == 0.0 {
                0.0
            } else if cs >= 1.0 {
                1.0
            } else {
                (cb / (1.0 - cs)).min(1.0)
            }
        }
        BlendMode::ColorBurn => {
            if cb >= 1.0 {
                1.0
            } else if cs <= 0.0 {
                0.0
            } else {
                1.0 - ((1.0 - cb) / cs).min(1.0)
            }
        }
        BlendMode::HardLight => hard_light(cb, cs),
        BlendMode::SoftLight => {
            if cs <= 0.5 {
                cb - (1.0 - 2.0 * cs) * cb * (1.0 - cb)
            } else {
                let d = if cb <= 0.25 {
                    ((16.0 * cb - 12.0) * cb + 4.0) * cb
                } else {
                    cb.sqrt()
                };
                cb + (2.0 * cs - 1.0) * (d - cb)
            }
        }
        BlendMode::Difference => (cb - cs).abs(),
        BlendMode::Exclusion => cb + cs - 2.0 * cb * cs,
        BlendMode::Hue
        | BlendMode::Saturation
        | BlendMode::Color
        | BlendMode::Luminosity
        | BlendMode::PlusLighter => cs,
    }
}

fn lum(c: [f32; 3]) -> f32 {
    0.3 * c[0] + 0.59 * c[1] + 0.11 * c[2]
}

fn clip_color(c: [f32; 3]) -> [f32; 3] {
    let l = lum(c);
    let n = c[0].min(c[1]).min(c[2]);
    let x = c[0].max(c[1]).max(c[2]);
    let mut c = c;
    if n < 0.0 {
        c = c.map(|v| l + (v - l) * l / (l - n));
    }
    if x > 1.0 {
        c = c.map(|v| l + (v - l) * (1.0 - l) / (x - l));
    }
    c
}

fn set_lum(c: [f32; 3], l: f32) -> [f32; 3] {
    let d = l - lum(c);
    clip_color(c.map(|v| v + d))
}

fn sat(c: [f32; 3]) -> f32 {
    c[0].max(c[1]).max(c[2]) - c[0].min(c[1]).min(c[2])
}

/// The largest component s, the smallest 0, the middle one in proportion.
fn set_sat(c: [f32; 3], s: f32) -> [f32; 3] {
    let n = c[0].min(c[1]).min(c[2]);
    let x = c[0].max(c[1]).max(c[2]);
    if x > n {
        c.map(|v| (v - n) * s / (x - n))
    } else {
        [0.0; 3]
    }
}

/// B(Cb, Cs) on unpremultiplied colours.
pub(crate) fn blend(mode: BlendMode, cb: [f32; 3], cs: [f32; 3]) -> [f32; 3] {
    match mode {
        BlendMode::Hue => set_lum(set_sat(cs, sat(cb)), lum(cb)),
        BlendMode::Saturation => set_lum(set_sat(cb, sat(cs)), lum(cb)),
        BlendMode::Color => set_lum(cs, lum(cb)),
        BlendMode::Luminosity => set_lum(cb, lum(cs)),
        _ => [0, 1, 2].map(|i| separable(mode, cb[i], cs[i])),
    }
}

/// A premultiplied source `s` over a premultiplied backdrop `b` with `mode`:
/// co = cs·(1 − αb) + cb·(1 − αs) + αs·αb·B(Cb, Cs), αo = αs + αb·(1 − αs) (`plus-lighter`:
/// min(1, s + b)).
pub(crate) fn composite_blend(mode: BlendMode, b: [f32; 4], s: [f32; 4]) -> [f32; 4] {
    if mode == BlendMode::PlusLighter {
        return [0, 1, 2, 3].map(|i| (b[i] + s[i]).min(1.0));
    }
    let (ab, as_) = (b[3], s[3]);
    let unmul = |p: [f32; 4]| {
        if p[3] > 0.0 {
            [p[0] / p[3], p[1] / p[3], p[2] / p[3]].map(|v| v.clamp(0.0, 1.0))
        } else {
            [0.0; 3]
        }
    };
    let mixed = blend(mode, unmul(b), unmul(s));
    let mut out = [0.0; 4];
    for i in 0..3 {
        out[i] = s[i] * (1.0 - ab) + b[i] * (1.0 - as_) + as_ * ab * mixed[i];
    }
    out[3] = as_ + ab * (1.0 - as_);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_follow_the_specification_on_opaque_colours() {
        let (b, s) = ([0.8, 0.4, 0.2, 1.0], [0.5, 0.5, 1.0, 1.0]);
        let c = |m| composite_blend(m, b, s);
        let close = |a: [f32; 4], e: [f32; 4]| a.iter().zip(&e).all(|(x, y)| (x - y).abs() < 1e-6);
        assert!(close(c(BlendMode::Normal), s));
        assert!(close(c(BlendMode::Multiply), [0.4, 0.2, 0.2, 1.0]));
        assert!(close(c(BlendMode::Screen), [0.9, 0.7, 1.0, 1.0]));
        assert!(close(c(BlendMode::Darken), [0.5, 0.4, 0.2, 1.0]));
        assert!(close(c(BlendMode::Difference), [0.3, 0.1, 0.8, 1.0]));
        assert!(close(c(BlendMode::Exclusion), [0.5, 0.5, 0.8, 1.0]));
        // Luminosity keeps the backdrop's hue: lum(result) = lum(source).
        let l = c(BlendMode::Luminosity);
        assert!((lum([l[0], l[1], l[2]]) - lum([0.5, 0.5, 1.0])).abs() < 1e-6);
        // A transparent backdrop leaves the source; a transparent source, the backdrop.
        for m in [BlendMode::Multiply, BlendMode::Hue, BlendMode::ColorBurn] {
            assert!(close(composite_blend(m, [0.0; 4], s), s));
            assert!(close(composite_blend(m, b, [0.0; 4]), b));
        }
    }
}
