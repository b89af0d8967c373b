//! Streaming outputs. Uniform results are computed and encoded [`BLOCK`] vertices at a time —
//! whole segments grouped into a block, or one segment of more vertices split into blocks of its
//! parameter range — so that memory stays bounded whatever the sample count. The encoders
//! ([`Writer`]) write JSON, CSV, binary and SVG a block at a time into any [`Write`].

use crate::args::Backend;
use casteljau::gpu::{AdaptiveEngine, AdaptiveFrame, GpuContext, UniformEngine, UniformFrame};
use casteljau::tolerance::{FlattenOptions, Flattening};
use casteljau::{
    evaluate_cpu, AttributeSet, Curve, Dim, Error, Method, Request, Result, Sampling, Segment,
    SegmentSamples, Tessellation,
};
use glam::DVec3;
use std::io::Write;

/// Vertices computed and encoded at a time: at most ~23 MB of samples with every attribute.
pub(crate) const BLOCK: usize = 1 << 18;

/// Output encodings, chosen by the extension of `-o`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Format {
    /// `{"segments": [{"t": […], "points": […], "tangent"?, "normal"?, "curvature"?}]}`.
    Json,
    /// A header, then one row per vertex.
    Csv,
    /// Little-endian f32 (see [`BIN_MAGIC`]).
    Bin,
    /// One polyline per segment.
    Svg,
}

impl Format {
    /// The format of a lower-case extension; JSON when there is none.
    pub(crate) fn from_extension(ext: Option<&str>) -> Format {
        match ext {
            Some("csv") => Format::Csv,
            Some("bin") => Format::Bin,
            Some("svg") => Format::Svg,
            _ => Format::Json,
        }
    }
}

/// Magic bytes of the binary format.
pub(crate) const BIN_MAGIC: &[u8; 4] = b"CSTL";

/// What the header of an output needs to know before the first vertex.
pub(crate) struct Header<'a> {
    pub(crate) format: Format,
    /// Which attributes every vertex carries.
    pub(crate) attributes: AttributeSet,
    /// Number of segments.
    pub(crate) segments: usize,
    /// Dimension of segment i.
    pub(crate) dim: &'a dyn Fn(usize) -> Dim,
    /// Vertex count of segment i (the binary header lists them first).
    pub(crate) count: &'a dyn Fn(usize) -> usize,
    /// x/y bounds (min x, min y, max x, max y) for the SVG view box.
    pub(crate) bounds: [f64; 4],
}

impl<'a> Header<'a> {
    /// The header of an output of `segments`: their dimensions (`dim`), the vertex counts
    /// `count`, and for SVG a view box from the segments' bounding boxes, which hold every vertex.
    pub(crate) fn of_segments(
        format: Format,
        attributes: AttributeSet,
        segments: &[Segment],
        dim: &'a dyn Fn(usize) -> Dim,
        count: &'a dyn Fn(usize) -> usize,
    ) -> Self {
        Header {
            format,
            attributes,
            segments: segments.len(),
            dim,
            count,
            bounds: if format == Format::Svg {
                segment_bounds(segments)
            } else {
                [0.0; 4]
            },
        }
    }
}

/// One member of a JSON segment object; [`Field::All`] is every member from one set of samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Field {
    All,
    T,
    Points,
    Tangent,
    Normal,
    Curvature,
}

/// Encodes one output a block at a time. Call order: [`Writer::begin`], then per segment
/// `begin_segment`, per field `begin_field`, `part`…, `end_field`, then `end_segment`; last
/// [`Writer::finish`]. Errors are I/O errors naming `name`.
pub(crate) struct Writer<'w> {
    w: &'w mut dyn Write,
    name: String,
    format: Format,
    attributes: AttributeSet,
    dim: Dim,
    /// Index of the current segment, and whether one was written.
    segment: usize,
    any_segment: bool,
    /// Vertices of the current field written so far.
    vertex: usize,
    any_field: bool,
}

impl<'w> Writer<'w> {
    /// Write the header.
    pub(crate) fn begin(w: &'w mut dyn Write, name: &str, header: &Header) -> Result<Self> {
        let mut out = Writer {
            w,
            name: name.to_string(),
            format: header.format,
            attributes: header.attributes,
            dim: Dim::Two,
            segment: 0,
            any_segment: false,
            vertex: 0,
            any_field: false,
        };
        match header.format {
            Format::Json => out.put(b"{\"segments\":[")?,
            Format::Csv => {
                let mut line = String::from("segment,vertex,t,x,y,z");
                let a = header.attributes;
                for (on, cols) in [
                    (a.tangent, ",tx,ty,tz"),
                    (a.normal, ",nx,ny,nz"),
                    (a.curvature, ",curvature"),
                ] {
                    if on {
                        line.push_str(cols);
                    }
                }
                line.push('\n');
                out.put(line.as_bytes())?;
            }
            Format::Bin => {
                let a = header.attributes;
                let bits = u32::from(a.tangent)
                    | (u32::from(a.normal) << 1)
                    | (u32::from(a.curvature) << 2);
                let mut head = BIN_MAGIC.to_vec();
                for v in [1u32, header.segments as u32, bits] {
                    head.extend_from_slice(&v.to_le_bytes());
                }
                out.put(&head)?;
                for i in 0..header.segments {
                    let mut rec = ((header.count)(i) as u32).to_le_bytes().to_vec();
                    rec.extend_from_slice(&((header.dim)(i).count() as u32).to_le_bytes());
                    out.put(&rec)?;
                }
            }
            Format::Svg => {
                let [x0, y0, x1, y1] = header.bounds;
                let (w, h) = ((x1 - x0).max(1e-9), (y1 - y0).max(1e-9));
                let m = 0.05 * w.max(h);
                let stroke = 0.002 * w.max(h);
                let head = format!(
                    "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"{} {} {} {}\" width=\"800\" height=\"{}\">\n<g transform=\"scale(1,-1)\" fill=\"none\" stroke=\"#1f4e9c\" stroke-width=\"{stroke}\">\n",
                    x0 - m,
                    -(y1 + m),
                    w + 2.0 * m,
                    h + 2.0 * m,
                    (800.0 * (h + 2.0 * m) / (w + 2.0 * m)).round().max(1.0)
                );
                out.put(head.as_bytes())?;
            }
        }
        Ok(out)
    }

    fn put(&mut self, bytes: &[u8]) -> Result<()> {
        self.w
            .write_all(bytes)
            .map_err(|e| crate::io::io_error(std::path::Path::new(&self.name), e))
    }

    fn number(&mut self, x: f64) -> Result<()> {
        // JSON: shortest round-trip digits; `null` for a non-finite value.
        serde_json::to_writer(&mut *self.w, &x).map_err(|e| {
            crate::io::io_error(std::path::Path::new(&self.name), std::io::Error::from(e))
        })
    }

    fn coords(&mut self, p: DVec3) -> Result<()> {
        self.put(b"[")?;
        self.number(p.x)?;
        self.put(b",")?;
        self.number(p.y)?;
        if self.dim == Dim::Three {
            self.put(b",")?;
            self.number(p.z)?;
        }
        self.put(b"]")
    }

    /// The fields a segment split into blocks is written in, one pass over its blocks each: JSON
    /// keeps each member's values together, so it needs one pass per member; the other formats
    /// write whole vertices.
    pub(crate) fn split_fields(&self) -> Vec<Field> {
        if self.format != Format::Json {
            return vec![Field::All];
        }
        let a = self.attributes;
        let mut fields = vec![Field::T, Field::Points];
        for (on, f) in [
            (a.tangent, Field::Tangent),
            (a.normal, Field::Normal),
            (a.curvature, Field::Curvature),
        ] {
            if on {
                fields.push(f);
            }
        }
        fields
    }

    /// Start segment `index` of dimension `dim`.
    pub(crate) fn begin_segment(&mut self, index: usize, dim: Dim) -> Result<()> {
        self.segment = index;
        self.dim = dim;
        self.any_field = false;
        match self.format {
            Format::Json => {
                let sep: &[u8] = if self.any_segment { b",{" } else { b"{" };
                self.put(sep)?;
            }
            Format::Svg => self.put(b"<polyline points=\"")?,
            Format::Csv | Format::Bin => {}
        }
        self.any_segment = true;
        Ok(())
    }

    /// Start a field of the current segment.
    pub(crate) fn begin_field(&mut self, field: Field) -> Result<()> {
        self.vertex = 0;
        let name = match (self.format, field) {
            (Format::Json, Field::T) => "t",
            (Format::Json, Field::Points) => "points",
            (Format::Json, Field::Tangent) => "tangent",
            (Format::Json, Field::Normal) => "normal",
            (Format::Json, Field::Curvature) => "curvature",
            // Whole vertices, or a whole JSON object: no member name of its own.
            _ => return Ok(()),
        };
        let sep = if self.any_field { "," } else { "" };
        self.any_field = true;
        self.put(format!("{sep}\"{name}\":[").as_bytes())
    }

    /// The next block of vertices of the current segment, for `field`.
    pub(crate) fn part(&mut self, field: Field, s: &SegmentSamples) -> Result<()> {
        match self.format {
            Format::Json if field == Field::All => {
                for f in self.split_fields() {
                    self.begin_field(f)?;
                    self.part(f, s)?;
                    self.end_field(f)?;
                }
                Ok(())
            }
            Format::Json => self.json_part(field, s),
            Format::Csv => self.csv_part(s),
            Format::Bin => self.bin_part(s),
            Format::Svg => {
                let mut text = String::new();
                for p in &s.points {
                    text.push_str(&format!("{},{} ", p.x, p.y));
                }
                self.put(text.as_bytes())
            }
        }
    }

    fn json_part(&mut self, field: Field, s: &SegmentSamples) -> Result<()> {
        let (scalars, points): (&[f64], &[DVec3]) = match field {
            Field::T => (&s.t, &[]),
            Field::Points => (&[], &s.points),
            Field::Tangent => (&[], s.tangent.as_deref().unwrap_or(&[])),
            Field::Normal => (&[], s.normal.as_deref().unwrap_or(&[])),
            Field::Curvature => (s.curvature.as_deref().unwrap_or(&[]), &[]),
            Field::All => unreachable!("written member by member"),
        };
        for &x in scalars {
            self.separator()?;
            self.number(x)?;
        }
        for &p in points {
            self.separator()?;
            self.coords(p)?;
        }
        Ok(())
    }

    /// The comma before every value of a field but its first.
    fn separator(&mut self) -> Result<()> {
        self.vertex += 1;
        if self.vertex > 1 {
            self.put(b",")?;
        }
        Ok(())
    }

    fn csv_part(&mut self, s: &SegmentSamples) -> Result<()> {
        let mut text = String::new();
        for (k, p) in s.points.iter().enumerate() {
            text.push_str(&format!(
                "{},{},{},{},{},{}",
                self.segment,
                self.vertex + k,
                s.t[k],
                p.x,
                p.y,
                p.z
            ));
            for v in [&s.tangent, &s.normal].into_iter().flatten() {
                text.push_str(&format!(",{},{},{}", v[k].x, v[k].y, v[k].z));
            }
            if let Some(c) = &s.curvature {
                text.push_str(&format!(",{}", c[k]));
            }
            text.push('\n');
        }
        self.vertex += s.points.len();
        self.put(text.as_bytes())
    }

    fn bin_part(&mut self, s: &SegmentSamples) -> Result<()> {
        let dims = self.dim.count();
        let mut out = Vec::new();
        let mut put = |x: f64| out.extend_from_slice(&(x as f32).to_le_bytes());
        for k in 0..s.points.len() {
            put(s.t[k]);
            s.points[k].to_array()[..dims].iter().for_each(|&x| put(x));
            for v in [&s.tangent, &s.normal].into_iter().flatten() {
                v[k].to_array()[..dims].iter().for_each(|&x| put(x));
            }
            if let Some(c) = &s.curvature {
                put(c[k]);
            }
        }
        self.vertex += s.points.len();
        self.put(&out)
    }

    /// End a field of the current segment.
    pub(crate) fn end_field(&mut self, field: Field) -> Result<()> {
        if self.format == Format::Json && field != Field::All {
            self.put(b"]")?;
        }
        Ok(())
    }

    /// End the current segment.
    pub(crate) fn end_segment(&mut self) -> Result<()> {
        match self.format {
            Format::Json => self.put(b"}"),
            Format::Svg => self.put(b"\"/>\n"),
            Format::Csv | Format::Bin => Ok(()),
        }
    }

    /// A whole segment from one set of samples.
    pub(crate) fn segment(&mut self, index: usize, dim: Dim, s: &SegmentSamples) -> Result<()> {
        self.begin_segment(index, dim)?;
        self.begin_field(Field::All)?;
        self.part(Field::All, s)?;
        self.end_field(Field::All)?;
        self.end_segment()
    }

    /// Close the document.
    pub(crate) fn finish(mut self) -> Result<()> {
        match self.format {
            Format::Json => self.put(b"]}\n"),
            Format::Svg => self.put(b"</g>\n</svg>\n"),
            Format::Csv | Format::Bin => Ok(()),
        }
    }
}

/// Encode a result held whole (adaptive tessellation, the demo's curves) into `w`; `dim` gives
/// each segment's dimension.
pub(crate) fn write_held(
    w: &mut dyn Write,
    name: &str,
    format: Format,
    attributes: AttributeSet,
    dim: &dyn Fn(usize) -> Dim,
    tess: &Tessellation,
) -> Result<()> {
    let header = Header {
        format,
        attributes,
        segments: tess.segments.len(),
        dim,
        count: &|i| tess.segments[i].points.len(),
        bounds: vertex_bounds(tess),
    };
    let mut out = Writer::begin(w, name, &header)?;
    for (i, s) in tess.segments.iter().enumerate() {
        out.segment(i, dim(i), s)?;
    }
    out.finish()
}

/// Bounding rectangle (min x, min y, max x, max y) of the vertices' x and y.
pub(crate) fn vertex_bounds(tess: &Tessellation) -> [f64; 4] {
    rect(tess.segments.iter().flat_map(|s| &s.points).copied())
}

/// Bounding rectangle of the segments themselves (tight boxes over their intervals): known before
/// any vertex is computed, and it holds every vertex of a uniform evaluation.
pub(crate) fn segment_bounds(segments: &[Segment]) -> [f64; 4] {
    rect(segments.iter().flat_map(|s| {
        let (lo, hi) = match s {
            Segment::Polynomial(c) => c.bounding_box(),
            Segment::Rational(c) => c.bounding_box(),
        };
        [lo, hi]
    }))
}

fn rect(points: impl Iterator<Item = DVec3>) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        b = [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)];
    }
    if !b.iter().all(|v| v.is_finite()) {
        return [0.0, 0.0, 1.0, 1.0];
    }
    b
}

/// Where blocks are computed: the f64 reference, or one GPU device, engine `E` and frame `F`
/// (its buffers reused block after block) for all of them.
pub(crate) enum Compute<E, F> {
    Cpu,
    Gpu(Box<(GpuContext, E, F)>),
}

impl<E, F: Default> Compute<E, F> {
    /// The f64 reference, or the GPU (adapter found, engine built; its name goes to stderr).
    fn start(
        backend: Backend,
        engine: impl FnOnce(&casteljau::wgpu::Device) -> Result<E>,
    ) -> Result<Self> {
        Ok(match backend {
            Backend::Cpu => Compute::Cpu,
            Backend::Gpu => {
                let ctx = GpuContext::headless()?;
                eprintln!("adapter: {}", ctx.describe());
                let engine = engine(&ctx.device)?;
                Compute::Gpu(Box::new((ctx, engine, F::default())))
            }
        })
    }
}

/// Uniform evaluation, a block at a time.
pub(crate) type Evaluator = Compute<UniformEngine, UniformFrame>;

/// Adaptive flattening, a batch at a time.
pub(crate) type Flattener = Compute<AdaptiveEngine, AdaptiveFrame>;

impl Evaluator {
    /// See [`Compute::start`].
    pub(crate) fn new(backend: Backend) -> Result<Self> {
        Self::start(backend, UniformEngine::new)
    }

    /// Check the whole request as this backend will take it, before any output is begun.
    pub(crate) fn check(&self, segments: &[Segment], request: &Request) -> Result<()> {
        match self {
            Compute::Cpu => request.validate(segments),
            Compute::Gpu(_) => UniformEngine::check(segments, request),
        }
    }

    fn eval(&mut self, segments: &[Segment], request: &Request) -> Result<Tessellation> {
        match self {
            Compute::Cpu => evaluate_cpu(segments, request),
            Compute::Gpu(g) => {
                let (ctx, engine, frame) = g.as_mut();
                engine.evaluate_in(&ctx.device, &ctx.queue, frame, segments, request)
            }
        }
    }
}

/// An error of a block, renumbered to the whole input: segment `offset + i`, and for a block of
/// one segment's range the vertex `first + k`.
fn renumber(e: Error, offset: usize, first: usize) -> Error {
    match e {
        Error::Segment { index, source } => {
            let source = match *source {
                Error::NonFiniteResult { vertex, value } => Error::NonFiniteResult {
                    vertex: vertex + first,
                    value,
                },
                other => other,
            };
            source.in_segment(index + offset)
        }
        other => other,
    }
}

/// Evaluate `request` (checked with [`Evaluator::check`] before the output was begun) on `segments` and
/// write every vertex through `out`, [`BLOCK`] vertices at a time.
pub(crate) fn uniform(
    evaluator: &mut Evaluator,
    segments: &[Segment],
    request: &Request,
    out: &mut Writer,
) -> Result<()> {
    let mut i = 0;
    while i < segments.len() {
        if request.count(i) > BLOCK {
            split(evaluator, segments, i, request, out)?;
            i += 1;
            continue;
        }
        let start = i;
        let mut total = 0;
        while i < segments.len() && total + request.count(i) <= BLOCK {
            total += request.count(i);
            i += 1;
        }
        let sub = match &request.sampling {
            Sampling::PerSegment(v) => request
                .clone()
                .sampling(Sampling::PerSegment(v[start..i].to_vec())),
            _ => request.clone(),
        };
        let tess = evaluator
            .eval(&segments[start..i], &sub)
            .map_err(|e| renumber(e, start, 0))?;
        for (k, s) in tess.segments.iter().enumerate() {
            out.segment(start + k, segments[start + k].dim(), s)?;
        }
    }
    Ok(())
}

/// Segment `i`, of more than [`BLOCK`] vertices, a block of its parameter range at a time (one
/// pass per field where the format needs it).
fn split(
    evaluator: &mut Evaluator,
    segments: &[Segment],
    i: usize,
    request: &Request,
    out: &mut Writer,
) -> Result<()> {
    let seg = &segments[i];
    let n = request.count(i);
    out.begin_segment(i, seg.dim())?;
    for field in out.split_fields() {
        out.begin_field(field)?;
        for first in (0..n).step_by(BLOCK) {
            let t: Vec<f64> = (first..(first + BLOCK).min(n))
                .map(|k| request.param(i, seg, k))
                .collect();
            let s = if field == Field::T {
                SegmentSamples {
                    t,
                    ..SegmentSamples::default()
                }
            } else {
                block_samples(evaluator, seg, request, t).map_err(|e| renumber(e, i, first))?
            };
            out.part(field, &s)?;
        }
        out.end_field(field)?;
    }
    out.end_segment()
}

/// The vertices of `seg` at parameters `t` (consecutive parameters of its uniform sampling).
/// de Casteljau and Horner evaluate the parameters as given; forward differencing steps over the
/// same parameters from the exact start of the block, on the piece of the segment they cover.
fn block_samples(
    evaluator: &mut Evaluator,
    seg: &Segment,
    request: &Request,
    t: Vec<f64>,
) -> Result<SegmentSamples> {
    let (a, b) = (t[0], t[t.len() - 1]);
    let tess = if request.method.is_forward() && t.len() >= 2 {
        let piece = match seg {
            Segment::Polynomial(c) => Segment::Polynomial(c.subsegment(a, b)?),
            Segment::Rational(c) => Segment::Rational(c.subsegment(a, b)?),
        };
        let sub = request.clone().sampling(Sampling::Uniform(t.len() as u32));
        evaluator.eval(&[piece], &sub)?
    } else {
        let method = if request.method.is_forward() {
            Method::DeCasteljau
        } else {
            request.method
        };
        let sub = request
            .clone()
            .sampling(Sampling::Params(t.clone()))
            .method(method);
        evaluator.eval(std::slice::from_ref(seg), &sub)?
    };
    let mut s = tess.segments.into_iter().next().unwrap_or_default();
    s.t = t;
    Ok(s)
}

impl Flattener {
    /// See [`Compute::start`].
    pub(crate) fn new(backend: Backend) -> Result<Self> {
        Self::start(backend, AdaptiveEngine::new)
    }

    fn flatten(&mut self, segments: &[Segment], options: &FlattenOptions) -> Result<Flattening> {
        match self {
            // All cores, blocks of segments (the same result as one thread).
            Compute::Cpu => casteljau::validate::flatten_cpu_parallel(segments, options),
            Compute::Gpu(g) => {
                let (ctx, engine, frame) = g.as_mut();
                engine.flatten_in(&ctx.device, &ctx.queue, frame, segments, options)
            }
        }
    }
}

/// Segments in the first adaptive batch; later batches aim at [`BLOCK`] vertices from the
/// vertices per segment seen so far.
const FIRST_BATCH: usize = 1024;

/// Flatten `segments` a batch at a time and hand each batch's result to `each` with the index of
/// its first segment (capped segments renumbered to the whole input), so that only one batch's
/// vertices are held.
pub(crate) fn adaptive(
    flattener: &mut Flattener,
    segments: &[Segment],
    options: &FlattenOptions,
    each: &mut dyn FnMut(usize, Flattening) -> Result<()>,
) -> Result<()> {
    let (mut start, mut batch) = (0, FIRST_BATCH);
    let (mut seen_segments, mut seen_vertices) = (0usize, 0usize);
    while start < segments.len() {
        let end = (start + batch).min(segments.len());
        let mut f = flattener
            .flatten(&segments[start..end], options)
            .map_err(|e| renumber(e, start, 0))?;
        f.capped.iter_mut().for_each(|i| *i += start);
        seen_segments += end - start;
        seen_vertices += f
            .tessellation
            .segments
            .iter()
            .map(|s| s.points.len())
            .sum::<usize>();
        each(start, f)?;
        start = end;
        let per_segment = seen_vertices.div_ceil(seen_segments.max(1)).max(1);
        batch = (BLOCK / per_segment).clamp(1, 1 << 16);
    }
    Ok(())
}
