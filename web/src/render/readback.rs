//! Drawing to an offscreen texture and reading the pixels back: the render test's eyes.
//!
//! The map callback only fires while the device is polled, and in a browser a blocking
//! `poll(wait)` never yields to the event loop that completes the map: so poll, sleep ~10 ms
//! on a JS timer, and check again.

use super::{RenderError, Renderer};
use crate::scene::{Camera, HeadScene};
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::JsCast;

pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Resolves after `ms` milliseconds on the page's event loop.
pub async fn sleep_ms(ms: i32) {
    let promise = js_sys::Promise::new(&mut |resolve, _| {
        let global = js_sys::global();
        let set_timeout = js_sys::Reflect::get(&global, &"setTimeout".into())
            .ok()
            .and_then(|f| f.dyn_into::<js_sys::Function>().ok());
        if let Some(f) = set_timeout {
            let _ = f.call2(&global, &resolve, &ms.into());
        }
    });
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
}

impl Renderer {
    /// Renders `scene` at `width` x `height` (width a multiple of 64) and returns RGBA8 rows.
    pub async fn render_to_pixels(
        &mut self,
        scene: &HeadScene,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<Vec<u8>, RenderError> {
        if self.format != FORMAT {
            return Err(RenderError::NotOffscreen);
        }
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let mut encoder = self.encode(scene, camera, &view, width, height);
        let row = width * 4;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (row * height) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        let done: Rc<RefCell<Option<Result<(), wgpu::BufferAsyncError>>>> = Rc::default();
        let flag = done.clone();
        buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| *flag.borrow_mut() = Some(r));
        for _ in 0..1000 {
            let _ = self.device.poll(wgpu::PollType::Poll);
            if let Some(r) = done.borrow_mut().take() {
                r?;
                let data = buffer
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| RenderError::ReadbackMap(format!("{e:?}")))?
                    .to_vec();
                buffer.unmap();
                return Ok(data);
            }
            sleep_ms(10).await;
        }
        Err(RenderError::ReadbackTimeout)
    }
}
