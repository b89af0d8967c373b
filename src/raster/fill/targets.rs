//! The render targets of one image: resolved and MSAA colour, stencil, and the backdrop copy
//! a blended group reads.

use super::*;

/// The render targets of one image: resolved colour (read back), MSAA colour, stencil, and the
/// copy of the resolved colour that a blended group reads (made the first time one does).
pub(super) struct Targets {
    pub(super) resolved: wgpu::Texture,
    pub(super) resolved_view: wgpu::TextureView,
    pub(super) color_view: Option<wgpu::TextureView>,
    pub(super) stencil_view: wgpu::TextureView,
    pub(super) backdrop: Option<(wgpu::Texture, wgpu::TextureView)>,
}

impl Targets {
    pub(super) fn new(device: &wgpu::Device, width: u32, height: u32, msaa: u32) -> Self {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let target = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let copy = target | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING;
        let make =
            |label, format, samples, usage| texture(device, label, size, format, samples, usage);
        let resolved = make("casteljau fill resolved", COLOR, 1, copy);
        let color = (msaa > 1).then(|| make("casteljau fill msaa", COLOR, msaa, target));
        let stencil = make("casteljau fill stencil", STENCIL, msaa, target);
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        Self {
            resolved_view: view(&resolved),
            color_view: color.as_ref().map(view),
            stencil_view: view(&stencil),
            resolved,
            backdrop: None,
        }
    }

    /// Copy the resolved colour into the backdrop texture (in `encoder`) and return its view.
    pub(super) fn copy_backdrop(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
    ) -> &wgpu::TextureView {
        let size = self.resolved.size();
        let (copy, view) = self.backdrop.get_or_insert_with(|| {
            let usage = wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING;
            let t = texture(device, "casteljau backdrop", size, COLOR, 1, usage);
            let v = t.create_view(&Default::default());
            (t, v)
        });
        encoder.copy_texture_to_texture(self.resolved.as_image_copy(), copy.as_image_copy(), size);
        view
    }

    /// A fill pass: cleared to `clear` (or continuing what is there when `None`), stencil
    /// cleared, MSAA resolved into `resolved` at its end.
    pub(super) fn pass<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        clear: Option<[f64; 4]>,
    ) -> wgpu::RenderPass<'e> {
        let clear_stencil = |store| wgpu::Operations {
            load: wgpu::LoadOp::Clear(0),
            store,
        };
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("casteljau fill"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: self.color_view.as_ref().unwrap_or(&self.resolved_view),
                depth_slice: None,
                resolve_target: self.color_view.as_ref().map(|_| &self.resolved_view),
                ops: wgpu::Operations {
                    load: match clear {
                        Some(bg) => wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0],
                            g: bg[1],
                            b: bg[2],
                            a: bg[3],
                        }),
                        None => wgpu::LoadOp::Load,
                    },
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.stencil_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: Some(clear_stencil(wgpu::StoreOp::Discard)),
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }
}
