//! The wgpu side: device acquisition, the one render pipeline, uploads and read-back.
//!
//! Determinism: no MSAA, one draw per view in a fixed order, depth test `Less`; antialiasing is
//! done by supersampling and a CPU box filter (see `super::resolve`), which gives the same bytes
//! on every run of the same machine.

use super::camera::Camera;
use super::scene::{Scene, Vertex, Wrap};
use crate::error::{Error, Result};
use image::RgbaImage;
use wgpu::util::DeviceExt;

/// Line shown when wgpu finds no adapter at all.
pub const NO_ADAPTER_HINT: &str = "no graphics adapter found (wgpu saw no Vulkan, GL or Metal device); \
on Debian/Ubuntu install the CPU rasterizer lavapipe: apt-get install mesa-vulkan-drivers";

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Per-view uniform stride: the dynamic-offset alignment every device accepts.
const UNIFORM_STRIDE: u64 = 256;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniform {
    view_proj: [[f32; 4]; 4],
    light_dir: [f32; 4],
    base_color: [f32; 4],
    params: [f32; 4],
}

/// Per-draw settings shared by all views.
#[derive(Clone, Copy, Debug)]
pub struct DrawSettings {
    /// Pixels per side of the rendered (supersampled) image.
    pub size: u32,
    pub lambert: bool,
    pub ambient: f32,
    /// Background, linear RGB.
    pub background: [f64; 3],
}

pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub max_texture_dim: u32,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

pub struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

pub struct GpuTexture {
    view: wgpu::TextureView,
    sampler: wgpu::Sampler,
}

impl Gpu {
    /// The adapter wgpu prefers (a discrete GPU over an integrated one over lavapipe;
    /// `WGPU_ADAPTER_NAME` / `WGPU_BACKEND` override), or an input error naming the package
    /// to install.
    pub fn new() -> Result<Gpu> {
        // Vulkan/Metal/DX12 first; GL only when none of those has a device, since probing
        // EGL prints warnings on headless machines. `WGPU_BACKEND` overrides both.
        let from_env = std::env::var_os("WGPU_BACKEND").is_some();
        let try_backends = |backends: wgpu::Backends| {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            if !from_env {
                desc.backends = backends;
            }
            let instance = wgpu::Instance::new(desc);
            pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(&instance, None)).ok()
        };
        let adapter = try_backends(wgpu::Backends::PRIMARY)
            .or_else(|| if from_env { None } else { try_backends(wgpu::Backends::SECONDARY) })
            .ok_or_else(|| Error::input("wgpu", NO_ADAPTER_HINT))?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("surftex render"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| Error::input("wgpu", format!("adapter {} refused a device: {e}", info.name)))?;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/render.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render view"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<ViewUniform>() as u64),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("render"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                front_face: wgpu::FrontFace::Ccw,
                // Both sides: open meshes (and inconsistently wound ones) show no holes.
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState { count: 1, mask: !0, alpha_to_coverage_enabled: false },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOR_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let max_texture_dim = limits.max_texture_dimension_2d;
        Ok(Gpu { device, queue, info, max_texture_dim, pipeline, layout })
    }

    /// One line naming the adapter, for stderr and the JSON summary.
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.device_type, self.info.backend)
    }

    pub fn upload_mesh(&self, scene: &Scene) -> GpuMesh {
        let vertices = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&scene.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&scene.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        GpuMesh { vertices, indices, index_count: scene.indices.len() as u32 }
    }

    /// Upload a mip chain (level 0 first, each level half the previous, as `mips::chain` builds).
    pub fn upload_texture(&self, levels: &[RgbaImage], wrap: [Wrap; 2]) -> GpuTexture {
        let (w, h) = levels[0].dimensions();
        let data: Vec<u8> = levels.iter().flat_map(|l| l.as_raw().iter().copied()).collect();
        let texture = self.device.create_texture_with_data(
            &self.queue,
            &wgpu::TextureDescriptor {
                label: Some("albedo"),
                size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                mip_level_count: levels.len() as u32,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8UnormSrgb,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            &data,
        );
        let mode = |w: Wrap| match w {
            Wrap::Repeat => wgpu::AddressMode::Repeat,
            Wrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
            Wrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
        };
        // Trilinear: linear within and between mip levels.
        let sampler = self.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("albedo"),
            address_mode_u: mode(wrap[0]),
            address_mode_v: mode(wrap[1]),
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        GpuTexture { view: texture.create_view(&Default::default()), sampler }
    }

    /// Render `cameras` in order, handing each image (`settings.size`² RGBA8, sRGB-encoded) to
    /// `sink` as its batch is read back, so that many views never sit in memory at full size.
    pub fn draw(
        &self,
        mesh: &GpuMesh,
        texture: &GpuTexture,
        base_color: [f32; 3],
        cameras: &[Camera],
        s: &DrawSettings,
        mut sink: impl FnMut(RgbaImage),
    ) -> Result<()> {
        if s.size > self.max_texture_dim {
            return Err(Error::input(
                "--size",
                format!("{} pixels (with supersampling) exceeds this adapter's limit of {}", s.size, self.max_texture_dim),
            ));
        }
        let uniforms: Vec<u8> = cameras
            .iter()
            .flat_map(|c| {
                let u = ViewUniform {
                    view_proj: c.view_proj().to_cols_array_2d(),
                    light_dir: c.light_dir().extend(0.0).to_array(),
                    base_color: [base_color[0], base_color[1], base_color[2], 1.0],
                    params: [if s.lambert { 1.0 } else { 0.0 }, s.ambient, 0.0, 0.0],
                };
                let mut bytes = bytemuck::bytes_of(&u).to_vec();
                bytes.resize(UNIFORM_STRIDE as usize, 0);
                bytes
            })
            .collect();
        let uniform_buf = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("views"),
            contents: &uniforms,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render view"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &uniform_buf,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<ViewUniform>() as u64),
                    }),
                },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&texture.view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&texture.sampler) },
            ],
        });
        let extent = wgpu::Extent3d { width: s.size, height: s.size, depth_or_array_layers: 1 };
        let color = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("color"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let color_view = color.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let row_bytes = s.size * 4;
        let padded_row = row_bytes.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let view_bytes = padded_row as u64 * s.size as u64;
        // Read back in batches that stay well under any device's buffer-size limit.
        let per_batch = ((256u64 << 20) / view_bytes).clamp(1, cameras.len().max(1) as u64) as usize;
        for (batch_idx, batch) in cameras.chunks(per_batch).enumerate() {
            let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: view_bytes * batch.len() as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render") });
            for k in 0..batch.len() {
                let view_index = batch_idx * per_batch + k;
                {
                    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("view"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view: &color_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(wgpu::Color {
                                    r: s.background[0],
                                    g: s.background[1],
                                    b: s.background[2],
                                    a: 1.0,
                                }),
                                store: wgpu::StoreOp::Store,
                            },
                        })],
                        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                            view: &depth_view,
                            depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                            stencil_ops: None,
                        }),
                        ..Default::default()
                    });
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, &bind_group, &[(view_index as u64 * UNIFORM_STRIDE) as u32]);
                    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, 0..1);
                }
                encoder.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture: &color,
                        mip_level: 0,
                        origin: wgpu::Origin3d::ZERO,
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer: &readback,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: k as u64 * view_bytes,
                            bytes_per_row: Some(padded_row),
                            rows_per_image: Some(s.size),
                        },
                    },
                    extent,
                );
            }
            self.queue.submit([encoder.finish()]);
            let (tx, rx) = std::sync::mpsc::channel();
            readback.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = tx.send(r);
            });
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| Error::Internal(format!("GPU wait failed: {e}")))?;
            rx.recv()
                .map_err(|_| Error::Internal("GPU read-back never completed".into()))?
                .map_err(|e| Error::Internal(format!("GPU read-back failed: {e}")))?;
            {
                let mapped = readback
                    .get_mapped_range(..)
                    .map_err(|e| Error::Internal(format!("GPU read-back mapping failed: {e}")))?;
                for k in 0..batch.len() {
                    let base = k * view_bytes as usize;
                    let mut pixels = Vec::with_capacity((row_bytes * s.size) as usize);
                    for y in 0..s.size as usize {
                        let row = base + y * padded_row as usize;
                        pixels.extend_from_slice(&mapped[row..row + row_bytes as usize]);
                    }
                    sink(RgbaImage::from_raw(s.size, s.size, pixels).expect("size matches"));
                }
            }
            readback.unmap();
        }
        Ok(())
    }
}
