//! Shader checks that need no GPU: every kernel validates with naga, and the WGSL structs match
//! their Rust twins in size and field offsets. (Unit tests: the layouts are crate-internal.)

use crate::gpu::layout::{
    AdaptiveParams, DrawArgs, Params, Piece, ScanParams, SegmentRecord, VertexAttributes,
};
use crate::gpu::{layout, shaders, Kernel};
use std::mem::{offset_of, size_of};

fn module(kernel: Kernel) -> naga::Module {
    let src = shaders::source(kernel);
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{}: {}", kernel.entry_point(), e.emit_to_string(&src)))
}

#[test]
fn every_kernel_validates_with_naga() {
    // The adaptive kernels also build with the small and cubic array sizes, and the walk's hull
    // builds with every size the engine makes.
    let mut small = [
        Kernel::AdaptiveRanges,
        Kernel::AdaptiveWalk,
        Kernel::AdaptiveWalkEval,
        Kernel::AdaptiveEval,
    ]
    .map(|k| {
        [
            (k, shaders::source_with_points(k, shaders::SMALL_POINTS)),
            (k, shaders::source_with_points(k, shaders::CUBIC_POINTS)),
        ]
    })
    .concat();
    for points in [
        shaders::CUBIC_POINTS,
        shaders::SMALL_POINTS,
        crate::gpu::MAX_POINTS,
    ] {
        let src = shaders::walk_source(points, true);
        assert!(src.contains("const WALK_HULL: bool = true;"));
        let stride = if points > shaders::SMALL_POINTS { 4 } else { 1 };
        assert!(src.contains(&format!("const HULL_STRIDE: u32 = {stride}u;")));
        small.push((Kernel::AdaptiveWalk, src));
    }
    let polynomial = shaders::polynomial_walk_source();
    assert!(polynomial.contains("const WALK_POLYNOMIAL: bool = true;"));
    small.push((Kernel::AdaptiveWalk, polynomial.clone()));
    // The plane walk stores x and y through a vec2 view of the positions binding.
    let xy = shaders::xy_stores(polynomial);
    assert!(xy.contains("positions_xy[2u * i] = v.xy;"));
    small.push((Kernel::AdaptiveWalk, xy));
    // So do the cubic builds of the uniform kernels.
    let cubic = [(
        Kernel::DeCasteljau,
        shaders::source_with_points(Kernel::DeCasteljau, shaders::CUBIC_POINTS),
    )]
    .into_iter()
    .chain(
        shaders::cubic_builds(&shaders::CPU_BLOCKS)
            .into_iter()
            .map(|(k, b, a)| (k, shaders::cubic_source(k, b, a))),
    )
    .chain([1, 4, 16, 64].map(|b| {
        let k = Kernel::DeCasteljau;
        (k, shaders::small_source(k, b))
    }))
    .collect::<Vec<_>>();
    // And every one of them in the variants the engines make (position-only by default; the
    // uniform engine's without explicit parameters, alone and with positions only, and for
    // weights of 1 and z = 0).
    let everything: Vec<(Kernel, String)> = small
        .iter()
        .chain(&cubic)
        .cloned()
        .chain(Kernel::ALL.iter().map(|&k| (k, shaders::source(k))))
        .collect();
    let variants: Vec<(Kernel, String)> = everything
        .iter()
        .filter(|(_, src)| src.contains("const ATTRIBUTES: bool = true;"))
        .flat_map(|(k, src)| {
            let p = shaders::positions_only(src.clone());
            let even = shaders::evenly_spaced(p.clone());
            [
                (*k, shaders::planar(shaders::polynomial(even.clone()))),
                (*k, shaders::polynomial(src.clone())),
                (*k, shaders::planar(src.clone())),
                (*k, even),
                (*k, shaders::evenly_spaced(src.clone())),
                (*k, p),
            ]
        })
        .collect();
    assert!(variants.iter().all(|(_, src)| {
        src.contains("const ATTRIBUTES: bool = false;")
            || src.contains("const EXPLICIT_U: bool = false;")
            || src.contains("const POLYNOMIAL: bool = true;")
            || src.contains("const PLANE: bool = true;")
    }));
    assert!(variants.len() > cubic.len());
    for (kernel, src) in small.iter().chain(&cubic).chain(&variants) {
        let m = naga::front::wgsl::parse_str(src)
            .unwrap_or_else(|e| panic!("{}: {}", kernel.entry_point(), e.emit_to_string(src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&m)
        .unwrap_or_else(|e| panic!("small {} does not validate: {e:?}", kernel.entry_point()));
    }
    for kernel in Kernel::ALL {
        let m = module(kernel);
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&m)
        .unwrap_or_else(|e| panic!("{} does not validate: {e:?}", kernel.entry_point()));
        let entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(
            entries,
            vec![kernel.entry_point()],
            "one entry point per file, named like the kernel"
        );
        assert_eq!(
            m.entry_points[0].workgroup_size,
            [kernel.workgroup_size(), 1, 1]
        );
    }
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
    let src = shaders::SHARED;
    for (name, value) in [
        ("MAX_POINTS", layout::MAX_POINTS),
        ("ATTR_T", layout::ATTR_T),
        ("ATTR_TANGENT", layout::ATTR_TANGENT),
        ("ATTR_NORMAL", layout::ATTR_NORMAL),
        ("ATTR_CURVATURE", layout::ATTR_CURVATURE),
        ("FLAG_3D", layout::FLAG_3D),
        ("FLAG_EXPLICIT_U", layout::FLAG_EXPLICIT_U),
    ] {
        let line = format!("const {name}: u32 = {value}u;");
        assert!(src.contains(&line), "shared.wgsl should contain `{line}`");
    }
    // The Stirling table's rows are MAX_POINTS long in every build of forward differencing.
    let line = format!("const STIRLING_STRIDE: u32 = {}u;", layout::MAX_POINTS);
    assert!(
        shaders::source(Kernel::ForwardDifferencing).contains(&line),
        "forward_differencing.wgsl should contain `{line}`"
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
    let src = shaders::ADAPTIVE_SHARED;
    for (name, value) in [
        ("STATUS_OVER_CAP", layout::STATUS_OVER_CAP),
        ("STATUS_UNIFORM", layout::STATUS_UNIFORM),
        ("STATUS_WALK", layout::STATUS_WALK),
        ("STATUS_PLACED", layout::STATUS_PLACED),
    ] {
        let line = format!("const {name}: u32 = {value}u;");
        assert!(
            src.contains(&line),
            "adaptive_shared.wgsl should contain `{line}`"
        );
    }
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
    check_layout!(&m, "View", View, [scale, offset]);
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
    let src = shaders::STROKE_SHARED;
    for (name, value) in [
        ("STROKE_START_CAP", layout::STROKE_START_CAP),
        ("STROKE_END_CAP", layout::STROKE_END_CAP),
        ("STROKE_JOIN_NEXT", layout::STROKE_JOIN_NEXT),
        ("STROKE_STYLED", layout::STROKE_STYLED),
        ("STROKE_CAP_SHIFT", layout::STROKE_CAP_SHIFT),
        ("STROKE_JOIN_SHIFT", layout::STROKE_JOIN_SHIFT),
    ] {
        let line = format!("const {name}: u32 = {value}u;");
        assert!(
            src.contains(&line),
            "stroke_shared.wgsl should contain `{line}`"
        );
    }
}
