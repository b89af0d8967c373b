//! The `#[repr(C)]` twins of `shaders/fill_paths.wgsl` and `shaders/composite.wgsl` (checked by
//! naga in `src/layout_tests.rs`) and the encoding of a paint into them.

use super::*;

/// Pixel → clip transform of the fill shader. WGSL twin: `View` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct View {
    /// Scale.
    pub scale: [f32; 2],
    /// Offset.
    pub offset: [f32; 2],
    /// (Sub-pixels per pixel side, unused): paints are evaluated at output pixel centres.
    pub sub: [f32; 2],
}

/// Per-path uniform of the fill shader. WGSL twin: `PathUniform` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct PathUniform {
    /// Straight RGBA of a solid paint.
    pub color: [f32; 4],
    /// Bounding box (min x, min y, max x, max y) in pixels.
    pub bounds: [f32; 4],
    /// The fan's common vertex.
    pub anchor: [f32; 2],
    /// `PAINT_SOLID`, `PAINT_LINEAR` or `PAINT_RADIAL`.
    pub kind: u32,
    /// `SPREAD_PAD`, `SPREAD_REFLECT` or `SPREAD_REPEAT`.
    pub spread: u32,
    /// Render-target pixel → gradient x: (a, b, c, unused) for a·x + b·y + c.
    pub to_x: [f32; 4],
    /// Render-target pixel → gradient y.
    pub to_y: [f32; 4],
    /// Linear: (x1, y1, x2, y2); radial: (focus, centre − focus).
    pub geometry: [f32; 4],
    /// Radial: (focal radius, radius − focal radius, unused, unused).
    pub radii: [f32; 4],
    /// The first of the gradient's stops in the stop buffer.
    pub first_stop: u32,
    /// How many stops.
    pub stop_count: u32,
    /// Padding.
    pub _pad: [u32; 2],
}

/// One gradient stop of the fill shader. WGSL twin: `StopUniform` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct StopUniform {
    /// Straight RGBA.
    pub color: [f32; 4],
    /// Offset in [0, 1].
    pub offset: f32,
    /// Padding.
    pub _pad0: f32,
    /// Padding.
    pub _pad1: f32,
    /// Padding.
    pub _pad2: f32,
}

/// Parameters of a composite or mask step. WGSL twin: `CompositeUniform` in
/// `shaders/composite.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct CompositeUniform {
    /// The group's opacity.
    pub opacity: f32,
    /// `MASK_ALPHA` or `MASK_LUMINANCE`.
    pub kind: u32,
    /// Padding.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
}

/// Paint kinds of [`PathUniform::kind`].
pub(crate) const PAINT_SOLID: u32 = 0;
pub(crate) const PAINT_LINEAR: u32 = 1;
pub(crate) const PAINT_RADIAL: u32 = 2;

/// The paint fields of `uniform` for `paint`, its stops appended to `stops`; `ss` is the
/// sub-pixel grid side (render-target pixels per drawing pixel).
pub(super) fn paint_uniform(
    uniform: &mut PathUniform,
    paint: &Paint,
    ss: u32,
    stops: &mut Vec<StopUniform>,
) {
    match paint {
        Paint::Solid(c) => {
            uniform.color = c.map(|v| v as f32);
            uniform.kind = PAINT_SOLID;
        }
        Paint::Gradient(g) => {
            let Some(inv) = g.inverse().filter(|_| !g.stops.is_empty()) else {
                uniform.color = [0.0; 4];
                uniform.kind = PAINT_SOLID;
                return;
            };
            // Target pixel → drawing pixel (÷ ss) → gradient coordinates.
            let inv = inv * glam::DAffine2::from_scale(DVec2::splat(1.0 / f64::from(ss)));
            let (m, t) = (inv.matrix2, inv.translation);
            uniform.to_x = [m.x_axis.x as f32, m.y_axis.x as f32, t.x as f32, 0.0];
            uniform.to_y = [m.x_axis.y as f32, m.y_axis.y as f32, t.y as f32, 0.0];
            match g.kind {
                GradientKind::Linear { start, end } => {
                    uniform.kind = PAINT_LINEAR;
                    uniform.geometry = [start.x, start.y, end.x, end.y].map(|v| v as f32);
                }
                GradientKind::Radial {
                    center,
                    radius,
                    focus,
                    focal_radius,
                } => {
                    uniform.kind = PAINT_RADIAL;
                    let c = center - focus;
                    uniform.geometry = [focus.x, focus.y, c.x, c.y].map(|v| v as f32);
                    uniform.radii = [
                        focal_radius as f32,
                        (radius - focal_radius) as f32,
                        0.0,
                        0.0,
                    ];
                }
            }
            uniform.spread = match g.spread {
                Spread::Pad => 0,
                Spread::Reflect => 1,
                Spread::Repeat => 2,
            };
            uniform.first_stop = stops.len() as u32;
            uniform.stop_count = g.stops.len() as u32;
            stops.extend(g.stops.iter().map(|s| StopUniform {
                color: s.color.map(|v| v as f32),
                offset: s.offset as f32,
                ..Default::default()
            }));
        }
    }
}
