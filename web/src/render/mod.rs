//! The 3D view, behind a small seam in the manner of wgpu's example framework: build once
//! ([`Renderer::new`]), [`Renderer::resize`], [`Renderer::render`] a [`HeadScene`]. It knows
//! nothing of calibration. WebGPU where the browser has an adapter, WebGL2 otherwise
//! ([`surface_and_adapter`]), limits from `downlevel_webgl2_defaults` so the
//! same device request works on both.

mod readback;

pub use readback::sleep_ms;

/// Why the 3D view cannot be drawn: the browser's graphics, not the page's state.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Multisampling other than 1 or 4 was asked for (the caller's bug).
    #[error("{0} samples: 1 or 4")]
    Samples(u32),
    /// The canvas refused a drawing surface.
    #[error("cannot draw on the canvas: {0}")]
    Canvas(#[from] wgpu::CreateSurfaceError),
    /// No graphics adapter for the backend asked for.
    #[error("no graphics adapter ({backend:?}): {reason}")]
    NoAdapter {
        /// The backend asked for.
        backend: Backend,
        /// The browser's or wgpu's reason.
        reason: String,
    },
    /// The adapter refused a device with the limits WebGL2 has.
    #[error("the graphics device was refused: {0}")]
    Device(#[from] wgpu::RequestDeviceError),
    /// The adapter cannot present to this canvas.
    #[error("the canvas cannot be presented to by this adapter")]
    NotPresentable,
    /// [`Renderer::render`] on a renderer made to draw offscreen (the caller's bug).
    #[error("this renderer draws offscreen only")]
    OffscreenOnly,
    /// Offscreen rendering on a renderer made to present (the caller's bug).
    #[error("offscreen rendering needs a renderer made with present = false")]
    NotOffscreen,
    /// The surface reported a validation error.
    #[error("surface validation error")]
    SurfaceValidation,
    /// Reading the offscreen frame back failed.
    #[error("readback failed: {0}")]
    Readback(#[from] wgpu::BufferAsyncError),
    /// The mapped readback buffer could not be read.
    #[error("readback map failed: {0}")]
    ReadbackMap(String),
    /// The readback did not complete in about ten seconds.
    #[error("readback timed out")]
    ReadbackTimeout,
}

use crate::scene::{Camera, HeadScene, Mesh, Vertex, build_mesh, palette};
use web_sys::HtmlCanvasElement;
use wgpu::util::DeviceExt;

pub use crate::options::{Backend, DEFAULT_SAMPLES};

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

const SHADER: &str = r#"
struct Uniforms { view_proj: mat4x4<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;
struct VOut { @builtin(position) pos: vec4<f32>, @location(0) color: vec4<f32> };
@vertex fn vs(@location(0) p: vec3<f32>, @location(1) c: vec4<f32>) -> VOut {
    var o: VOut;
    o.pos = u.view_proj * vec4<f32>(p, 1.0);
    o.color = c;
    return o;
}
@fragment fn fs(i: VOut) -> @location(0) vec4<f32> { return i.color; }
"#;

/// Render targets that follow the size: the multisampled colour (none at 1 sample, where
/// the pass draws straight into the frame) and depth.
struct Targets {
    width: u32,
    height: u32,
    color: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
}

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    surface: Option<(wgpu::Surface<'static>, wgpu::SurfaceConfiguration)>,
    format: wgpu::TextureFormat,
    opaque: wgpu::RenderPipeline,
    ghost: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    capacity: u64,
    targets: Option<Targets>,
    samples: u32,
    /// "WebGPU" or "WebGL2", for the status bar and the tests.
    pub backend_name: String,
}

/// A named point on the page's performance timeline (`performance.getEntriesByType("mark")`):
/// where the seconds to the first frame go, for docs/benchmarks.md and the end-to-end test.
pub fn mark(name: &str) {
    if let Some(p) = web_sys::window().and_then(|w| w.performance()) {
        let _ = p.mark(name);
    }
}

/// Whether this page has `navigator.gpu` at all (no adapter asked for).
fn has_navigator_gpu() -> bool {
    web_sys::window().is_some_and(|w| {
        js_sys::Reflect::get(&w.navigator(), &"gpu".into()).is_ok_and(|g| !g.is_undefined())
    })
}

/// The canvas's surface and an adapter for it, asking each browser API once: WebGPU first
/// (where asked, or on `Auto` where the page has it), with no surface yet because a canvas
/// that has given a WebGPU context cannot give a WebGL2 one; then WebGL2, which needs its
/// surface to find an adapter. (`wgpu::util::new_instance_with_webgpu_detection` asks for a
/// WebGPU adapter to decide, then the renderer asks again to use it; on SwiftShader the
/// first frame did not move measurably either way, docs/benchmarks.md, but the second
/// request is not needed.)
async fn surface_and_adapter(
    canvas: HtmlCanvasElement,
    backend: Backend,
) -> Result<(wgpu::Surface<'static>, wgpu::Adapter), RenderError> {
    let options = |surface| wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::default(),
        force_fallback_adapter: false,
        compatible_surface: surface,
        apply_limit_buckets: false,
    };
    let instance = |backends| {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        wgpu::Instance::new(desc)
    };
    if backend != Backend::WebGl2 && has_navigator_gpu() {
        let webgpu = instance(wgpu::Backends::BROWSER_WEBGPU);
        mark("headcal:instance");
        match webgpu.request_adapter(&options(None)).await {
            Ok(adapter) => {
                let surface = webgpu.create_surface(wgpu::SurfaceTarget::Canvas(canvas))?;
                return Ok((surface, adapter));
            }
            Err(e) if backend == Backend::WebGpu => {
                return Err(RenderError::NoAdapter {
                    backend,
                    reason: e.to_string(),
                });
            }
            Err(_) => {}
        }
    } else if backend == Backend::WebGpu {
        return Err(RenderError::NoAdapter {
            backend,
            reason: "this browser has no WebGPU".into(),
        });
    }
    let gl = instance(wgpu::Backends::GL);
    mark("headcal:instance");
    let surface = gl.create_surface(wgpu::SurfaceTarget::Canvas(canvas))?;
    let adapter = gl
        .request_adapter(&options(Some(&surface)))
        .await
        .map_err(|e| RenderError::NoAdapter {
            backend,
            reason: e.to_string(),
        })?;
    Ok((surface, adapter))
}

impl Renderer {
    /// A renderer for `canvas`. With `present` false the canvas only anchors the adapter
    /// (WebGL2 needs a surface to find one) and frames go to offscreen textures. `samples`
    /// is 1 or 4 (multisampling).
    pub async fn new(
        canvas: HtmlCanvasElement,
        backend: Backend,
        present: bool,
        samples: u32,
    ) -> Result<Self, RenderError> {
        if samples != 1 && samples != 4 {
            return Err(RenderError::Samples(samples));
        }
        let (w, h) = (canvas.width().max(1), canvas.height().max(1));
        let (surface, adapter) = surface_and_adapter(canvas, backend).await?;
        mark("headcal:adapter");
        let info = adapter.get_info();
        let backend_name = match info.backend {
            wgpu::Backend::BrowserWebGpu => "WebGPU".to_string(),
            wgpu::Backend::Gl => "WebGL2".to_string(),
            other => format!("{other:?}"),
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("headcal"),
                required_limits: wgpu::Limits::downlevel_webgl2_defaults()
                    .using_resolution(adapter.limits()),
                ..Default::default()
            })
            .await?;
        mark("headcal:device");

        let (surface, format) = if present {
            let mut config = surface
                .get_default_config(&adapter, w, h)
                .ok_or(RenderError::NotPresentable)?;
            // Palette colours are display values: prefer a non-sRGB format so they show as
            // written and the offscreen render test sees the same numbers.
            let caps = surface.get_capabilities(&adapter);
            if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
                config.format = *f;
            }
            config.alpha_mode = wgpu::CompositeAlphaMode::Opaque;
            surface.configure(&device, &config);
            (Some((surface, config.clone())), config.format)
        } else {
            (None, readback::FORMAT)
        };

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("head"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("uniforms"),
            size: 64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("uniforms"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("head"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let make = |translucent: bool| {
            let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(if translucent { "ghost" } else { "opaque" }),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(!translucent),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: Some(if translucent {
                            wgpu::BlendState::ALPHA_BLENDING
                        } else {
                            wgpu::BlendState::REPLACE
                        }),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = make(false);
        let ghost = make(true);
        let capacity = 64 * 1024;
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vertices"),
            size: capacity,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Renderer {
            device,
            queue,
            surface,
            format,
            opaque,
            ghost,
            uniforms,
            bind_group,
            vertices,
            capacity,
            targets: None,
            samples,
            backend_name,
        })
    }

    /// Follows the canvas's size in device pixels.
    pub fn resize(&mut self, width: u32, height: u32) {
        let (width, height) = (width.max(1), height.max(1));
        if let Some((surface, config)) = self.surface.as_mut() {
            if config.width != width || config.height != height {
                config.width = width;
                config.height = height;
                surface.configure(&self.device, config);
            }
        }
    }

    fn targets(&mut self, width: u32, height: u32) -> &Targets {
        let stale = self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height);
        if stale {
            let samples = self.samples;
            let make = |format, label| {
                self.device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some(label),
                        size: wgpu::Extent3d {
                            width,
                            height,
                            depth_or_array_layers: 1,
                        },
                        mip_level_count: 1,
                        sample_count: samples,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            self.targets = Some(Targets {
                width,
                height,
                color: (samples > 1).then(|| make(self.format, "msaa colour")),
                depth: make(DEPTH, "depth"),
            });
        }
        self.targets.as_ref().expect("just made")
    }

    fn upload(&mut self, mesh: &Mesh, camera: &Camera, aspect: f64) -> (u32, u32) {
        let vp = camera.view_projection(aspect);
        let m: Vec<f32> = vp.as_slice().iter().map(|&v| v as f32).collect();
        self.queue
            .write_buffer(&self.uniforms, 0, bytemuck::cast_slice(&m));
        let mut all = mesh.opaque.clone();
        all.extend_from_slice(&mesh.translucent);
        let bytes: &[u8] = bytemuck::cast_slice(&all);
        if bytes.len() as u64 > self.capacity {
            self.capacity = (bytes.len() as u64).next_power_of_two();
            self.vertices = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vertices"),
                    contents: &vec![0u8; self.capacity as usize],
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                });
        }
        self.queue.write_buffer(&self.vertices, 0, bytes);
        (mesh.opaque.len() as u32, mesh.translucent.len() as u32)
    }

    /// Encodes one frame of `scene` into `view` (the resolve target).
    fn encode(
        &mut self,
        scene: &HeadScene,
        camera: &Camera,
        view: &wgpu::TextureView,
        width: u32,
        height: u32,
    ) -> wgpu::CommandEncoder {
        let mesh = build_mesh(scene);
        let (n_opaque, n_ghost) = self.upload(&mesh, camera, width as f64 / height as f64);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        let bg = palette::BACKGROUND;
        let targets = self.targets(width, height);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("head"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: targets.color.as_ref().unwrap_or(view),
                    depth_slice: None,
                    resolve_target: targets.color.as_ref().map(|_| view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0],
                            g: bg[1],
                            b: bg[2],
                            a: 1.0,
                        }),
                        // The samples are resolved into the frame; without them the frame
                        // itself is the attachment and must be kept.
                        store: if targets.color.is_some() {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            pass.set_pipeline(&self.opaque);
            pass.draw(0..n_opaque, 0..1);
            if n_ghost > 0 {
                pass.set_pipeline(&self.ghost);
                pass.draw(n_opaque..n_opaque + n_ghost, 0..1);
            }
        }
        encoder
    }

    /// Draws `scene` on the canvas.
    pub fn render(&mut self, scene: &HeadScene, camera: &Camera) -> Result<(), RenderError> {
        let Some((surface, config)) = self.surface.as_ref() else {
            return Err(RenderError::OffscreenOnly);
        };
        let (w, h) = (config.width, config.height);
        let frame = match surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                surface.configure(&self.device, config);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(RenderError::SurfaceValidation);
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let encoder = self.encode(scene, camera, &view, w, h);
        self.queue.submit([encoder.finish()]);
        self.queue.present(frame);
        Ok(())
    }
}
