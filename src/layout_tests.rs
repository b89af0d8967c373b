//! Shader checks that need no GPU: every kernel validates with naga, and the WGSL structs match
//! their Rust twins in size and field offsets. (Unit tests: the layouts are crate-internal.)

use crate::gpu::layout::{
    AdaptiveParams, DrawArgs, Params, Piece, ScanParams, SegmentRecord, VertexAttributes,
};
use crate::gpu::shaders::ShaderBuild;
use crate::gpu::{layout, shaders, Kernel};
use std::mem::{offset_of, size_of};

fn module(kernel: Kernel) -> naga::Module {
    let src = shaders::source(kernel);
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{}: {}", kernel.entry_point(), e.emit_to_string(&src)))
}

fn validator() -> naga::valid::Validator {
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
}

/// `build` parsed, validated, and with its override constants applied as wgpu applies them
/// (an override it sets that the module lacks is an error there too).
fn built(build: &ShaderBuild) -> naga::Module {
    let src = build.source();
    let name = build.kernel.entry_point();
    let m = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
    let info = validator()
        .validate(&m)
        .unwrap_or_else(|e| panic!("{build:?} does not validate: {e:?}"));
    let mut constants = naga::back::PipelineConstants::default();
    for (n, v) in &build.constants {
        constants.insert(n.to_string(), *v);
    }
    let stage = Some((naga::ShaderStage::Compute, name));
    let (out, _) = naga::back::pipeline_constants::process_overrides(&m, &info, stage, &constants)
        .unwrap_or_else(|e| panic!("{build:?}: {e}"));
    out.into_owned()
}

/// The value of constant `name` of `m` (a literal after naga's constant evaluation), or of
/// override `name` once resolved.
fn constant(m: &naga::Module, name: &str) -> Option<f64> {
    let named = |n: &Option<String>| n.as_deref() == Some(name);
    let init = match m.constants.iter().find(|(_, c)| named(&c.name)) {
        Some((_, c)) => c.init,
        None => m.overrides.iter().find(|(_, o)| named(&o.name))?.1.init?,
    };
    match m.global_expressions[init] {
        naga::Expression::Literal(l) => Some(match l {
            naga::Literal::U32(v) => f64::from(v),
            naga::Literal::I32(v) => f64::from(v),
            naga::Literal::F32(v) => f64::from(v),
            naga::Literal::F64(v) => v,
            naga::Literal::Bool(v) => f64::from(u8::from(v)),
            naga::Literal::AbstractInt(v) => v as f64,
            naga::Literal::AbstractFloat(v) => v,
            _ => return None,
        }),
        _ => None,
    }
}

/// Every constant of `expected` is declared in `m` with that value.
fn check_constants(m: &naga::Module, file: &str, expected: &[(&str, f64)]) {
    for (name, value) in expected {
        assert_eq!(
            constant(m, name),
            Some(*value),
            "{file}: `const {name}` should be {value}, as in Rust"
        );
    }
}

/// Every build the engines make (each validated by [`built`]).
fn every_build() -> Vec<ShaderBuild> {
    let mut all = crate::gpu::uniform::every_build(&shaders::BLOCKS);
    all.extend(crate::gpu::adaptive::every_build());
    all.extend(
        [
            Kernel::ScanBlock,
            Kernel::ScanAdd,
            Kernel::FanArgs,
            Kernel::StrokeCount,
            Kernel::StrokeWrite,
        ]
        .map(ShaderBuild::new),
    );
    all.push(ShaderBuild::new(Kernel::StrokeWrite).vec2_positions());
    all
}

#[test]
fn every_build_validates_with_its_overrides() {
    let all = every_build();
    for kernel in Kernel::ALL {
        assert!(
            all.iter().any(|b| b.kernel == kernel),
            "{kernel:?} has no build"
        );
    }
    let mut sizes = std::collections::BTreeSet::new();
    for build in &all {
        let m = built(build);
        // Each override the build sets holds its value (or was compacted away, unused by this
        // entry point).
        for (name, value) in &build.constants {
            let got = constant(&m, name);
            assert!(got.is_none() || got == Some(*value), "{build:?}: {name}");
        }
        sizes.insert(build.points);
        assert_eq!(constant(&m, "MAX_POINTS"), Some(f64::from(build.points)));
        let entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(entries, vec![build.kernel.entry_point()]);
        assert_eq!(
            m.entry_points[0].workgroup_size,
            [build.kernel.workgroup_size(), 1, 1]
        );
    }
    assert_eq!(sizes.into_iter().collect::<Vec<_>>(), [4, 8, 32]);
    // The switches the builds set are the ones the files declare, applied: a cubic block build
    // of forward differencing sets all three of its overrides.
    let fd = shaders::cubic_build(Kernel::ForwardDifferencing, 16, 8);
    assert_eq!(fd.get("ANCHOR_EVERY"), Some(8.0));
    assert_eq!(fd.get("SMALL_DEGREE"), Some(1.0));
    // An override the file lacks is refused, as wgpu refuses it.
    let wrong = ShaderBuild::new(Kernel::Fill).set("ANCHOR_EVERY", 4);
    let src = wrong.source();
    let m = naga::front::wgsl::parse_str(&src).unwrap();
    let info = validator().validate(&m).unwrap();
    let mut constants = naga::back::PipelineConstants::default();
    constants.insert("ANCHOR_EVERY".into(), 4.0);
    assert!(naga::back::pipeline_constants::process_overrides(
        &m,
        &info,
        Some((naga::ShaderStage::Compute, "fill")),
        &constants
    )
    .is_err());
}

fn wgsl_struct(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    for (_, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                return (
                    *span,
                    members
                        .iter()
                        .map(|mem| (mem.name.clone().unwrap_or_default(), mem.offset))
                        .collect(),
                );
            }
        }
    }
    panic!("struct {name} not found in the WGSL");
}

#[test]
fn rust_twins_match_the_wgsl_layout() {
    let m = module(Kernel::DeCasteljau);
    let (size, fields) = wgsl_struct(&m, "Segment");
    assert_eq!(size as usize, size_of::<SegmentRecord>(), "Segment size");
    let rust = [
        ("first_point", offset_of!(SegmentRecord, first_point)),
        ("degree", offset_of!(SegmentRecord, degree)),
        ("out_offset", offset_of!(SegmentRecord, out_offset)),
        ("out_count", offset_of!(SegmentRecord, out_count)),
        ("t0", offset_of!(SegmentRecord, t0)),
        ("t1", offset_of!(SegmentRecord, t1)),
        ("flags", offset_of!(SegmentRecord, flags)),
        ("chunk", offset_of!(SegmentRecord, chunk)),
    ];
    assert_eq!(
        fields,
        rust.iter()
            .map(|(n, o)| (n.to_string(), *o as u32))
            .collect::<Vec<_>>()
    );

    let (size, fields) = wgsl_struct(&m, "Params");
    assert_eq!(size as usize, size_of::<Params>(), "Params size");
    let rust = [
        ("segment_count", offset_of!(Params, segment_count)),
        ("vertex_count", offset_of!(Params, vertex_count)),
        ("attributes", offset_of!(Params, attributes)),
        ("chunk", offset_of!(Params, chunk)),
        ("row_stride", offset_of!(Params, row_stride)),
        ("flags", offset_of!(Params, flags)),
        ("equal_count", offset_of!(Params, equal_count)),
        ("_pad1", offset_of!(Params, _pad1)),
    ];
    assert_eq!(
        fields,
        rust.iter()
            .map(|(n, o)| (n.to_string(), *o as u32))
            .collect::<Vec<_>>()
    );

    let (size, fields) = wgsl_struct(&m, "Attributes");
    assert_eq!(
        size as usize,
        size_of::<VertexAttributes>(),
        "Attributes size"
    );
    let rust = [
        ("tangent_t", offset_of!(VertexAttributes, tangent_t)),
        (
            "normal_curvature",
            offset_of!(VertexAttributes, normal_curvature),
        ),
    ];
    assert_eq!(
        fields,
        rust.iter()
            .map(|(n, o)| (n.to_string(), *o as u32))
            .collect::<Vec<_>>()
    );
}

#[test]
fn wgsl_constants_match_rust() {
    let m = module(Kernel::ForwardDifferencing);
    let u = |v: u32| f64::from(v);
    check_constants(
        &m,
        "shared.wgsl",
        &[
            ("ATTR_T", u(layout::ATTR_T)),
            ("ATTR_TANGENT", u(layout::ATTR_TANGENT)),
            ("ATTR_NORMAL", u(layout::ATTR_NORMAL)),
            ("ATTR_CURVATURE", u(layout::ATTR_CURVATURE)),
            ("FLAG_3D", u(layout::FLAG_3D)),
            ("FLAG_UNIT_WEIGHTS", u(layout::FLAG_UNIT_WEIGHTS)),
            ("FLAG_EXPLICIT_U", u(layout::FLAG_EXPLICIT_U)),
            // The Stirling table's rows are MAX_POINTS long in every build.
            ("STIRLING_STRIDE", u(layout::MAX_POINTS)),
        ],
    );
}

#[cfg(feature = "raster")]
#[test]
fn line_render_shader_validates() {
    let src = include_str!("../shaders/render_lines.wgsl");
    let m =
        naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&m)
    .expect("render_lines.wgsl validates");
    let (size, fields) = wgsl_struct(&m, "LineUniforms");
    use crate::raster::lines::LineUniforms;
    assert_eq!(size as usize, size_of::<LineUniforms>());
    let rust = [
        ("scale", offset_of!(LineUniforms, scale)),
        ("offset", offset_of!(LineUniforms, offset)),
        ("color", offset_of!(LineUniforms, color)),
    ];
    assert_eq!(
        fields,
        rust.iter()
            .map(|(n, o)| (n.to_string(), *o as u32))
            .collect::<Vec<_>>()
    );
}

macro_rules! check_layout {
    ($m:expr, $wgsl:literal, $ty:ty, [$($field:ident),*]) => {{
        let (size, fields) = wgsl_struct($m, $wgsl);
        assert_eq!(size as usize, size_of::<$ty>(), "{} size", $wgsl);
        let rust = vec![$((stringify!($field).to_string(), offset_of!($ty, $field) as u32)),*];
        assert_eq!(fields, rust, "{} fields", $wgsl);
    }};
}

#[test]
fn adaptive_and_scan_layouts_match_rust() {
    let m = module(Kernel::AdaptiveWalk);
    check_layout!(
        &m,
        "Piece",
        Piece,
        [
            first_point,
            degree,
            uniform_chords,
            flags,
            t0,
            t1,
            limit,
            _pad,
            origin
        ]
    );
    check_layout!(
        &m,
        "AdaptiveParams",
        AdaptiveParams,
        [
            piece_count,
            cap,
            attributes,
            _pad0,
            tolerance,
            _pad1,
            _pad2,
            _pad3
        ]
    );
    check_layout!(
        &m,
        "DrawArgs",
        DrawArgs,
        [vertex_count, instance_count, first_vertex, first_instance]
    );
    assert_eq!(
        size_of::<DrawArgs>(),
        size_of::<wgpu::util::DrawIndirectArgs>()
    );
    for k in [Kernel::ScanBlock, Kernel::ScanAdd] {
        check_layout!(
            &module(k),
            "ScanParams",
            ScanParams,
            [len, row_stride, _pad0, _pad1]
        );
    }
    let u = |v: u32| f64::from(v);
    check_constants(
        &m,
        "adaptive_shared.wgsl",
        &[
            ("STATUS_OVER_CAP", u(layout::STATUS_OVER_CAP)),
            ("STATUS_UNIFORM", u(layout::STATUS_UNIFORM)),
            ("STATUS_WALK", u(layout::STATUS_WALK)),
            ("STATUS_PLACED", u(layout::STATUS_PLACED)),
        ],
    );
}

#[cfg(feature = "raster")]
#[test]
fn fill_shader_validates_and_its_layouts_match_rust() {
    use crate::raster::fill::{CompositeUniform, PathUniform, StopUniform, View};
    let src = shaders::FILL_PATHS;
    let m = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("fill_paths: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&m)
    .expect("fill_paths validates");
    check_layout!(&m, "View", View, [scale, offset, sub]);
    check_layout!(
        &m,
        "PathUniform",
        PathUniform,
        [
            color, bounds, anchor, kind, spread, to_x, to_y, geometry, radii, first_stop,
            stop_count, _pad
        ]
    );
    check_layout!(
        &m,
        "StopUniform",
        StopUniform,
        [color, offset, _pad0, _pad1, _pad2]
    );
    for (name, value) in [
        ("PAINT_SOLID", crate::raster::fill::PAINT_SOLID),
        ("PAINT_LINEAR", crate::raster::fill::PAINT_LINEAR),
        ("PAINT_RADIAL", crate::raster::fill::PAINT_RADIAL),
    ] {
        let line = format!("const {name}: u32 = {value}u;");
        assert!(
            src.contains(&line),
            "fill_paths.wgsl should contain `{line}`"
        );
    }
    let src = shaders::COMPOSITE;
    let c = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("composite: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&c)
    .expect("composite validates");
    check_layout!(
        &c,
        "CompositeUniform",
        CompositeUniform,
        [opacity, kind, _pad0, _pad1]
    );
    let fan = module(Kernel::FanArgs);
    check_layout!(
        &fan,
        "DrawArgs",
        DrawArgs,
        [vertex_count, instance_count, first_vertex, first_instance]
    );
    check_layout!(
        &fan,
        "ScanParams",
        ScanParams,
        [len, row_stride, _pad0, _pad1]
    );
}

#[test]
fn stroke_layouts_match_rust() {
    use crate::gpu::layout::{StrokeParams, StrokePiece};
    for k in [Kernel::StrokeCount, Kernel::StrokeWrite] {
        let m = module(k);
        check_layout!(
            &m,
            "StrokeParams",
            StrokeParams,
            [
                piece_count,
                row_stride,
                arc_tolerance,
                sliver,
                capacity,
                first_piece,
                _pad1,
                _pad2
            ]
        );
        check_layout!(
            &m,
            "StrokePiece",
            StrokePiece,
            [
                t_start,
                t_end,
                t_next,
                radius,
                miter_limit,
                flags,
                _pad0,
                _pad1,
                _pad2
            ]
        );
        check_layout!(
            &m,
            "DrawArgs",
            DrawArgs,
            [vertex_count, instance_count, first_vertex, first_instance]
        );
    }
    let u = |v: u32| f64::from(v);
    check_constants(
        &module(Kernel::StrokeWrite),
        "stroke_shared.wgsl",
        &[
            ("STROKE_START_CAP", u(layout::STROKE_START_CAP)),
            ("STROKE_END_CAP", u(layout::STROKE_END_CAP)),
            ("STROKE_JOIN_NEXT", u(layout::STROKE_JOIN_NEXT)),
            ("STROKE_STYLED", u(layout::STROKE_STYLED)),
            ("STROKE_CAP_SHIFT", u(layout::STROKE_CAP_SHIFT)),
            ("STROKE_JOIN_SHIFT", u(layout::STROKE_JOIN_SHIFT)),
            ("CAP_BUTT", u(layout::CAP_BUTT)),
            ("CAP_ROUND", u(layout::CAP_ROUND)),
            ("CAP_SQUARE", u(layout::CAP_SQUARE)),
            ("JOIN_MITER", u(layout::JOIN_MITER)),
            ("JOIN_ROUND", u(layout::JOIN_ROUND)),
            ("JOIN_BEVEL", u(layout::JOIN_BEVEL)),
            ("FAN_NONE", u(layout::FAN_NONE)),
            ("FAN_ARC", u(layout::FAN_ARC)),
            ("FAN_TIP", u(layout::FAN_TIP)),
            ("FAN_BEVEL", u(layout::FAN_BEVEL)),
            ("FAN_SQUARE", u(layout::FAN_SQUARE)),
            ("STROKE_PI", f64::from(std::f32::consts::PI)),
        ],
    );
}

#[test]
fn walk_tuning_matches_the_f64_walk() {
    use crate::tolerance::walk as w;
    let f = |v: f64| f64::from(v as f32);
    check_constants(
        &module(Kernel::AdaptiveWalk),
        "adaptive_walk.wgsl",
        &[
            ("WALK_TRIES", f64::from(w::WALK_TRIES)),
            ("WALK_TARGET", f(w::WALK_TARGET)),
            ("WALK_LOW", f(w::WALK_LOW)),
            ("WALK_LOW_CONIC", f(w::WALK_LOW_CONIC)),
            ("WALK_DENSITY_CAP", f(w::WALK_DENSITY_CAP)),
            ("WALK_MIN_STEP", f(w::WALK_MIN_STEP)),
            ("WALK_EPS", f(crate::tolerance::GPU_EPS)),
        ],
    );
    // The shader's constants are f32 values, each the rounding of the f64 walk's.
    assert_eq!(w::WALK_MIN_STEP, f64::from(w::WALK_MIN_STEP as f32));
}
