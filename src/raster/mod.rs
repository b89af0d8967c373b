//! Filled, anti-aliased rasterization of a [`Drawing`]: adaptive tessellation to a tolerance in
//! pixels, then coverage. On the GPU, the tessellation stays in its vertex buffer and a
//! stencil-then-cover render pass with MSAA fills it (`shaders/fill_paths.wgsl`); on the CPU,
//! the f64 reference tessellates and each pixel takes the exact area of the path inside it
//! (`raster_cpu`, the accumulation scheme of the font rasterizers). Both composite premultiplied
//! colour "over" in the order of the paths, both draw strokes thinner than a pixel by Skia's
//! hairline rule ([`Drawing::with_hairlines`]), and the result is read back once.
//!
//! GPU samples per pixel K ∈ {1, 4, 16, 64}: the adapter's 4× MSAA pattern (or the pixel centre
//! for K = 1) repeated on a √(K/4) × √(K/4) grid of sub-pixels (the GPU renders at that multiple
//! of the size and averages). The CPU's coverage is exact and does not depend on K.

mod blend;
mod coverage;
mod cpu;
pub(crate) mod fill;
mod font;
pub(crate) mod lines;
mod outline;
mod paint;
mod svg;

pub use blend::BlendMode;
pub use cpu::{raster_cpu, CpuCanvas};
pub use fill::PathRenderer;
pub use font::{check_font, text_drawing};
pub use lines::{fit_transform, LineRenderer};
pub use outline::{Drawing, FillPath, FillRule, Group, Mask, MaskKind, Stroke};
pub use paint::{Gradient, GradientKind, GradientStop, Paint, Spread};
pub use svg::{parse_svg, SvgLoader, MAX_DEPTH, MAX_PATHS};

use crate::error::Num;
use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::tolerance::{CapPolicy, FlattenOptions};
use glam::DVec2;

/// Largest width or height accepted.
pub const MAX_SIDE: u32 = 16_384;
/// Largest pixel count accepted (checked before any allocation).
pub const MAX_PIXELS: u64 = 1 << 26;

/// How to rasterize.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct RasterOptions {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Tessellation tolerance in pixels.
    pub tolerance: f64,
    /// Samples per pixel: 1, 4, 16 or 64.
    pub samples_per_pixel: u32,
    /// Background, straight RGBA8.
    pub background: [u8; 4],
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            width: 256,
            height: 256,
            tolerance: 0.1,
            samples_per_pixel: 16,
            background: [255; 4],
        }
    }
}

impl RasterOptions {
    /// Check sizes and settings (before anything is allocated).
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        let (w, h) = (self.width, self.height);
        if w == 0
            || h == 0
            || w > MAX_SIDE
            || h > MAX_SIDE
            || u64::from(w) * u64::from(h) > MAX_PIXELS
        {
            return bad(
                "size",
                format!("{w} × {h} pixels: need 1 to {MAX_SIDE} per side and at most {MAX_PIXELS} pixels"),
            );
        }
        if !matches!(self.samples_per_pixel, 1 | 4 | 16 | 64) {
            return bad(
                "samples-per-pixel",
                format!("need 1, 4, 16 or 64, got {}", self.samples_per_pixel),
            );
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad(
                "tolerance",
                format!(
                    "need a finite tolerance > 0 pixels, got {}",
                    Num(self.tolerance)
                ),
            );
        }
        Ok(())
    }

    /// (MSAA samples, sub-pixel grid side) for the samples per pixel.
    pub fn sampling(&self) -> (u32, u32) {
        match self.samples_per_pixel {
            1 => (1, 1),
            4 => (4, 1),
            16 => (4, 2),
            _ => (4, 4),
        }
    }
}

/// Map a drawing onto `width` × `height` pixels (scaling its canvas).
pub fn fit(drawing: &Drawing, width: u32, height: u32) -> Result<Drawing> {
    let (w, h) = (f64::from(width), f64::from(height));
    let m = glam::DAffine2::from_scale(DVec2::new(w / drawing.width, h / drawing.height));
    drawing.transformed(m, w, h)
}

fn flatten_options(options: &RasterOptions) -> FlattenOptions {
    FlattenOptions::tolerance(options.tolerance).on_cap(CapPolicy::Warn)
}

fn premultiplied(c: [f64; 4]) -> [f32; 4] {
    let a = c[3].clamp(0.0, 1.0);
    [
        (c[0] * a) as f32,
        (c[1] * a) as f32,
        (c[2] * a) as f32,
        a as f32,
    ]
}

fn background(options: &RasterOptions) -> [f32; 4] {
    let b = options.background.map(|v| f64::from(v) / 255.0);
    premultiplied(b)
}

/// A 2D render target of `size` with `samples` per pixel.
fn texture(
    device: &wgpu::Device,
    label: &str,
    size: wgpu::Extent3d,
    format: wgpu::TextureFormat,
    samples: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// Copy an RGBA8 texture into a new read-back buffer in `encoder`; returns it and its row pitch
/// in bytes (rows padded to `COPY_BYTES_PER_ROW_ALIGNMENT`).
fn copy_rgba(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> (wgpu::Buffer, u32) {
    let size = texture.size();
    let row = (size.width * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("casteljau image read-back"),
        size: u64::from(row) * u64::from(size.height),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: Some(size.height),
            },
        },
        size,
    );
    (staging, row)
}

/// Premultiplied f32 pixels → straight RGBA8.
fn to_image(width: u32, height: u32, px: &[[f32; 4]]) -> image::RgbaImage {
    let mut img = image::RgbaImage::new(width, height);
    for (p, c) in img.pixels_mut().zip(px) {
        let a = c[3].clamp(0.0, 1.0);
        let un = |v: f32| {
            if a > 0.0 {
                (v / a).clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let q = |v: f32| (v * 255.0 + 0.5) as u8;
        p.0 = [q(un(c[0])), q(un(c[1])), q(un(c[2])), q(a)];
    }
    img
}

/// The PNG file of `img` (8-bit RGBA, or RGB when every pixel is opaque): zlib level 5 with
/// adaptive row filters, the fastest setting that keeps the files within 1.25× resvg's bytes.
/// Exact-area anti-aliasing has finer edge values than resvg's 4 × 4 supersampled coverage, so
/// the same encoder settings as resvg's
/// (the `png` crate's defaults, level 6) give 1.18–1.21× its bytes; level 5 gives 1.22–1.24× in
/// 0.7–0.8× its time, level 2 1.30–1.33×, and the `png` crate's fast deflate (`fdeflate`)
/// 1.4–2.3× (suite and real-world corpus of `BENCHMARKS.md`).
pub fn encode_png(img: &image::RgbaImage) -> Result<Vec<u8>> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    let encoder =
        PngEncoder::new_with_quality(&mut bytes, CompressionType::Level(5), FilterType::Adaptive);
    // An opaque image (any opaque background) as RGB: a quarter fewer bytes to compress.
    let raw = img.as_raw();
    let result = if raw.chunks_exact(4).all(|p| p[3] == 255) {
        // Slices, not an iterator of arrays: this copy was a tenth of a batch's time.
        let mut rgb = vec![0u8; raw.len() / 4 * 3];
        for (d, s) in rgb.chunks_exact_mut(3).zip(raw.chunks_exact(4)) {
            d.copy_from_slice(&s[..3]);
        }
        encoder.write_image(
            &rgb,
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
    } else {
        encoder.write_image(
            raw,
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgba8,
        )
    };
    result.map_err(|e| Error::InvalidArgument {
        name: "image",
        reason: format!("PNG encoding failed: {e}"),
    })?;
    Ok(bytes)
}

/// Mean absolute difference of two images in 8-bit gray (luma of the colours composited on
/// white), in units of 1/255; `None` when the sizes differ.
pub fn mean_gray_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> Option<f64> {
    if a.dimensions() != b.dimensions() {
        return None;
    }
    let gray = |p: &image::Rgba<u8>| {
        let alpha = f64::from(p.0[3]) / 255.0;
        let on_white = |c: u8| f64::from(c) * alpha + 255.0 * (1.0 - alpha);
        0.299 * on_white(p.0[0]) + 0.587 * on_white(p.0[1]) + 0.114 * on_white(p.0[2])
    };
    let total: f64 = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (gray(p) - gray(q)).abs())
        .sum();
    Some(total / (f64::from(a.width()) * f64::from(a.height())).max(1.0))
}

/// The output size for a canvas of `w` × `h` units: both of `width`/`height`, one of them
/// (keeping the aspect ratio), `scale` × the canvas, or the canvas's natural size (one unit a
/// pixel, rounded as resvg rounds). Checked against [`MAX_SIDE`] and [`MAX_PIXELS`] before
/// anything is allocated. [`output_fit`] also gives the scale that maps the drawing onto it.
pub fn output_size(
    w: f64,
    h: f64,
    width: Option<u32>,
    height: Option<u32>,
    scale: Option<f64>,
) -> Result<(u32, u32)> {
    output_fit(w, h, width, height, scale).map(|f| (f.width, f.height))
}

/// An output image size and the scale from drawing units to its pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputFit {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels per drawing unit, per axis.
    pub scale: DVec2,
}

/// The output size of [`output_size`] with the scale that draws the canvas onto it: with both
/// `width` and `height`, the canvas stretched to them (each axis on its own); with one of them or
/// `scale`, one uniform scale (the other side rounded up to whole pixels); otherwise the natural
/// size, 1 unit = 1 pixel, never stretched: a canvas of 100.4 × 50.4 units is 100 × 50 pixels,
/// its edges where the document puts them.
pub fn output_fit(
    w: f64,
    h: f64,
    width: Option<u32>,
    height: Option<u32>,
    scale: Option<f64>,
) -> Result<OutputFit> {
    if let Some(s) = scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::InvalidArgument {
                name: "scale",
                reason: format!("need a finite scale > 0, got {}", Num(s)),
            });
        }
    }
    let (fw, fh, sx, sy) = match (width, height, scale) {
        (Some(a), Some(b), _) => (
            f64::from(a),
            f64::from(b),
            f64::from(a) / w,
            f64::from(b) / h,
        ),
        // The other side keeps the aspect ratio, at least one pixel.
        (Some(a), None, _) => {
            let s = f64::from(a) / w;
            (f64::from(a), (h * s).round().max(1.0), s, s)
        }
        (None, Some(b), _) => {
            let s = f64::from(b) / h;
            ((w * s).round().max(1.0), f64::from(b), s, s)
        }
        (None, None, Some(s)) => ((w * s).ceil(), (h * s).ceil(), s, s),
        (None, None, None) => (w.round().max(1.0), h.round().max(1.0), 1.0, 1.0),
    };
    let side = f64::from(MAX_SIDE);
    if !(fw >= 1.0 && fh >= 1.0 && fw <= side && fh <= side && fw * fh <= MAX_PIXELS as f64) {
        return Err(Error::InvalidArgument {
            name: "size",
            reason: format!(
                "{} × {} pixels: need 1 to {MAX_SIDE} per side and at most {MAX_PIXELS} pixels",
                Num(fw),
                Num(fh)
            ),
        });
    }
    Ok(OutputFit {
        width: fw as u32,
        height: fh as u32,
        scale: DVec2::new(sx, sy),
    })
}

/// Map a drawing onto the pixels of `fit` ([`output_fit`]).
pub fn fit_to(drawing: &Drawing, fit: &OutputFit) -> Result<Drawing> {
    let (w, h) = (f64::from(fit.width), f64::from(fit.height));
    drawing.transformed(glam::DAffine2::from_scale(fit.scale), w, h)
}

/// Parse a background colour (any SVG colour: `white`, `#rrggbb`, `rgba(…)`, `transparent`).
pub fn parse_color(text: &str) -> Result<[u8; 4]> {
    if text.trim().eq_ignore_ascii_case("transparent") {
        return Ok([0; 4]);
    }
    text.parse::<svgtypes::Color>()
        .map(|c| [c.red, c.green, c.blue, c.alpha])
        .map_err(|e| Error::InvalidArgument {
            name: "background",
            reason: format!("{}: {e}", outline::clip(text)),
        })
}

/// Parse an SVG document and rasterize it on the CPU as it is converted
/// ([`SvgLoader::load_streaming`] into a [`CpuCanvas`]): the whole [`Drawing`] never exists, so
/// memory is the usvg tree's, the canvas and one part's. `size` gets the document's size and
/// gives the options (their width and height are the image's) and the fit onto them (see
/// [`output_fit`]). Returns the image, the document's warnings and how many paths and segments
/// were painted.
pub fn rasterize_svg_cpu(
    loader: &SvgLoader,
    text: &str,
    path: &str,
    size: impl FnOnce(f64, f64) -> Result<(RasterOptions, OutputFit)>,
) -> Result<SvgRaster> {
    let ((canvas, _, paths, segments), warnings) = loader.load_streaming(
        text,
        path,
        |w, h| {
            let (options, fit) = size(w, h)?;
            Ok((CpuCanvas::new(&options)?, fit, 0usize, 0usize))
        },
        |(canvas, fit, paths, segments), part| {
            *paths += part.paths.len();
            *segments += part.segments().count();
            if fit.scale == DVec2::ONE {
                // Natural size: the drawing is in pixels already.
                canvas.paint(&part)
            } else {
                canvas.paint(&fit_to(&part, fit)?)
            }
        },
    )?;
    Ok(SvgRaster {
        image: canvas.finish(),
        warnings,
        paths,
        segments,
    })
}

/// What [`rasterize_svg_cpu`] made.
#[derive(Debug)]
#[non_exhaustive]
pub struct SvgRaster {
    /// The image, straight RGBA8.
    pub image: image::RgbaImage,
    /// The document's warnings, one line each.
    pub warnings: Vec<String>,
    /// Paths painted (masks' and clips' not counted).
    pub paths: usize,
    /// Their segments.
    pub segments: usize,
}

/// Rasterize `drawing` (in its own units) at `options`' size on the GPU of `ctx`, or on the CPU
/// when `ctx` is `None`. Builds the fill pipelines on each call; to render several drawings, keep
/// one [`PathRenderer`] and call [`PathRenderer::render`] with [`fit`] drawings.
pub fn rasterize(
    ctx: Option<&GpuContext>,
    drawing: &Drawing,
    options: &RasterOptions,
) -> Result<image::RgbaImage> {
    options.validate()?;
    let fitted = fit(drawing, options.width, options.height)?;
    match ctx {
        Some(ctx) => PathRenderer::new(&ctx.device)?.render(ctx, &fitted, options),
        None => raster_cpu(&fitted, options),
    }
}
