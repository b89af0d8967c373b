//! The render pipelines of the GPU fill: stencil states of both fill rules and of strokes, the
//! fan, cover and stroke pipelines, and the composite and mask passes of group layers.

use super::*;

pub(super) const STENCIL: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;
pub(super) const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Bytes of one [`PathUniform`].
pub(super) const PATH_UNIFORM: u64 = std::mem::size_of::<PathUniform>() as u64;

pub(super) fn stencil_face(
    compare: wgpu::CompareFunction,
    pass: wgpu::StencilOperation,
    fail: wgpu::StencilOperation,
) -> wgpu::StencilFaceState {
    wgpu::StencilFaceState {
        compare,
        fail_op: fail,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: pass,
    }
}

/// The stencil state of a stroke's triangles: every covering triangle counts, saturating (their
/// union is the stroke; a wrapping count could return to 0 under 256 overlaps).
pub(super) fn stroke_stencil() -> wgpu::StencilState {
    use wgpu::{CompareFunction as C, StencilOperation as S};
    let f = stencil_face(C::Always, S::IncrementClamp, S::Keep);
    wgpu::StencilState {
        front: f,
        back: f,
        read_mask: 0xff,
        write_mask: 0xff,
    }
}

/// The stencil state of the fan pass (winding into the stencil) or the cover pass (paint where
/// the rule says inside, and clear).
pub(super) fn stencil_state(rule: FillRule, cover: bool) -> wgpu::StencilState {
    use wgpu::{CompareFunction as C, StencilOperation as S};
    let (front, back, read_mask) = match (cover, rule) {
        (false, FillRule::NonZero) => (
            stencil_face(C::Always, S::IncrementWrap, S::Keep),
            stencil_face(C::Always, S::DecrementWrap, S::Keep),
            0xff,
        ),
        (false, FillRule::EvenOdd) => {
            let f = stencil_face(C::Always, S::Invert, S::Keep);
            (f, f, 0xff)
        }
        (true, rule) => {
            let f = stencil_face(C::NotEqual, S::Zero, S::Zero);
            (
                f,
                f,
                if rule == FillRule::EvenOdd {
                    0x01
                } else {
                    0xff
                },
            )
        }
    };
    wgpu::StencilState {
        front,
        back,
        read_mask,
        write_mask: 0xff,
    }
}

/// The passes of `shaders/fill_paths.wgsl`.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Pass {
    /// A path's fans into the stencil.
    Fan,
    /// A stroke's triangles into the stencil.
    Triangles,
    /// The bounding box, painted where the stencil says inside.
    Cover,
}

/// One render pipeline of `shaders/fill_paths.wgsl`.
pub(super) fn fill_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    msaa: u32,
    rule: FillRule,
    pass: Pass,
) -> wgpu::RenderPipeline {
    let cover = pass == Pass::Cover;
    let (label, vs, fs) = match pass {
        Pass::Cover => ("casteljau cover", "cover", "paint"),
        Pass::Fan => ("casteljau fan", "fan", "stencil_only"),
        Pass::Triangles => ("casteljau stroke", "triangles", "stencil_only"),
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: STENCIL,
            depth_write_enabled: Some(false),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: match pass {
                Pass::Triangles => stroke_stencil(),
                _ => stencil_state(rule, cover),
            },
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: msaa,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR,
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: match cover {
                    true => wgpu::ColorWrites::ALL,
                    false => wgpu::ColorWrites::empty(),
                },
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The pipelines of `shaders/composite.wgsl`: its bind group layout, `composite` and
/// `composite_blend` per MSAA count (1 and 4, with the fill passes' stencil attachment,
/// untouched) and `apply_mask`.
pub(super) fn composite_pipelines(
    device: &wgpu::Device,
) -> (
    wgpu::BindGroupLayout,
    Vec<(u32, wgpu::RenderPipeline, wgpu::RenderPipeline)>,
    wgpu::RenderPipeline,
) {
    let fragment = wgpu::ShaderStages::FRAGMENT;
    let texture_entry = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: fragment,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    };
    let bind = util::layout(
        device,
        "casteljau layer",
        &[
            texture_entry(0),
            util::entry(1, fragment, wgpu::BufferBindingType::Uniform, false),
            // The backdrop of `composite_blend` (the layer again for the other steps).
            texture_entry(2),
        ],
    );
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("casteljau layer"),
        bind_group_layouts: &[Some(&bind)],
        immediate_size: 0,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("composite"),
        source: wgpu::ShaderSource::Wgsl(crate::gpu::shaders::COMPOSITE.into()),
    });
    let make = |fs: &str, msaa: u32, blend: wgpu::BlendState, stencil: bool| {
        use wgpu::{CompareFunction as C, StencilOperation as S};
        let keep = stencil_face(C::Always, S::Keep, S::Keep);
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(fs),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("full_screen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: stencil.then(|| wgpu::DepthStencilState {
                format: STENCIL,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState {
                    front: keep,
                    back: keep,
                    read_mask: 0,
                    write_mask: 0,
                },
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: msaa,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOR,
                    blend: Some(blend),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    let over = wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING;
    let composites = [1u32, 4]
        .into_iter()
        .map(|m| {
            let replace = wgpu::BlendState::REPLACE;
            (
                m,
                make("composite", m, over, true),
                make("composite_blend", m, replace, true),
            )
        })
        .collect();
    // Destination × source alpha, in every channel.
    let multiply = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::SrcAlpha,
        operation: wgpu::BlendOperation::Add,
    };
    let apply_mask = make(
        "apply_mask",
        1,
        wgpu::BlendState {
            color: multiply,
            alpha: multiply,
        },
        false,
    );
    (bind, composites, apply_mask)
}
