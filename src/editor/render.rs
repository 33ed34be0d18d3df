//! The viewport's GPU side: a wgpu paint callback that renders the scene into its own colour
//! and depth targets and then composites that image into egui's pass (rerun's way).
//!
//! How it works: the UI builds a list of [`Vertex`] triangles (camera-facing quads for bones,
//! grid lines, joints and points, see `viewport.rs`) and a `clip_from_world` matrix.
//! [`ViewportCallback::prepare`] uploads them and draws them, depth-tested and 4× multisampled,
//! into an offscreen texture the size of the viewport; [`ViewportCallback::paint`] then draws
//! one full-screen triangle that samples that texture inside egui's own render pass, so egui's
//! pass settings (no depth buffer, one sample) never matter.

use eframe::egui_wgpu::{self, CallbackResources, CallbackTrait, ScreenDescriptor, wgpu};
use glam::Mat4;

/// Multisampling of the offscreen scene pass (4× is supported everywhere, lavapipe included).
const SCENE_SAMPLES: u32 = 4;
const SCENE_COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const SCENE_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// How a vertex's fragment is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Shading {
    /// Flat colour (grid lines, axes).
    Flat = 0,
    /// A round disc with a soft rim (joints, points); `uv` spans −1..1.
    Disc = 1,
    /// A bone: shaded across its width as if round; `uv.x` spans −1..1.
    Bone = 2,
    /// A disc whose alpha falls off to the rim (the contact shadow).
    SoftDisc = 3,
}

/// One vertex of the scene, in world space. Colours are gamma-space RGBA in 0..1, as egui's.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Vertex {
    pub pos_in_world: [f32; 3],
    pub shading: u32,
    pub color: [f32; 4],
    pub uv: [f32; 2],
}

/// What one frame of the viewport draws.
pub struct ViewportCallback {
    pub clip_from_world: Mat4,
    pub vertices: Vec<Vertex>,
    /// Size of the viewport in physical pixels.
    pub size_px: [u32; 2],
    pub background: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SceneUniforms {
    clip_from_world: [[f32; 4]; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CompositeUniforms {
    /// 1 when egui's target is an sRGB format (then gamma-space texels must be decoded).
    target_is_srgb: u32,
    _pad: [u32; 3],
}

struct Targets {
    size_px: [u32; 2],
    msaa_view: wgpu::TextureView,
    resolve_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    composite_bind_group: wgpu::BindGroup,
}

/// GPU objects that live as long as the app (stored in egui-wgpu's callback resources).
pub struct ViewportResources {
    scene_pipeline: wgpu::RenderPipeline,
    scene_uniforms: wgpu::Buffer,
    scene_bind_group: wgpu::BindGroup,
    vertex_buffer: wgpu::Buffer,
    vertex_capacity: usize,
    composite_pipeline: wgpu::RenderPipeline,
    composite_layout: wgpu::BindGroupLayout,
    composite_uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    targets: Option<Targets>,
}

const SCENE_SHADER: &str = r"
struct Uniforms { clip_from_world: mat4x4<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;

struct VIn {
    @location(0) pos: vec3<f32>,
    @location(1) shading: u32,
    @location(2) color: vec4<f32>,
    @location(3) uv: vec2<f32>,
};
struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) @interpolate(flat) shading: u32,
};

@vertex fn vs_main(v: VIn) -> VOut {
    var o: VOut;
    o.clip = u.clip_from_world * vec4<f32>(v.pos, 1.0);
    o.color = v.color;
    o.uv = v.uv;
    o.shading = v.shading;
    return o;
}

@fragment fn fs_main(v: VOut) -> @location(0) vec4<f32> {
    var c = v.color;
    if (v.shading == 1u) {
        let r2 = dot(v.uv, v.uv);
        if (r2 > 1.0) { discard; }
        let rim = smoothstep(0.62, 0.78, r2);
        let body = c.rgb * (0.78 + 0.22 * sqrt(1.0 - r2));
        c = vec4<f32>(mix(body, c.rgb * 0.35, rim), c.a);
    } else if (v.shading == 2u) {
        let x = clamp(v.uv.x, -1.0, 1.0);
        let light = 0.5 + 0.5 * sqrt(1.0 - x * x) + 0.12 * (1.0 - abs(x + 0.35));
        c = vec4<f32>(c.rgb * light, c.a);
    } else if (v.shading == 3u) {
        let r2 = dot(v.uv, v.uv);
        if (r2 > 1.0) { discard; }
        c = vec4<f32>(c.rgb, c.a * (1.0 - r2) * (1.0 - r2));
    }
    return c;
}
";

const COMPOSITE_SHADER: &str = r"
struct Uniforms { target_is_srgb: u32, _p0: u32, _p1: u32, _p2: u32 };
@group(0) @binding(0) var scene: texture_2d<f32>;
@group(0) @binding(1) var scene_sampler: sampler;
@group(0) @binding(2) var<uniform> u: Uniforms;

struct VOut { @builtin(position) clip: vec4<f32>, @location(0) uv: vec2<f32> };

@vertex fn vs_main(@builtin(vertex_index) i: u32) -> VOut {
    // One triangle that covers the viewport.
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var o: VOut;
    o.clip = vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
    o.uv = vec2<f32>(xy.x, 1.0 - xy.y);
    return o;
}

@fragment fn fs_main(v: VOut) -> @location(0) vec4<f32> {
    let c = textureSample(scene, scene_sampler, v.uv);
    if (u.target_is_srgb == 1u) {
        return vec4<f32>(pow(c.rgb, vec3<f32>(2.2)), c.a);
    }
    return c;
}
";

impl ViewportResources {
    /// Creates the pipelines; `target_format` is egui's render target format.
    #[must_use]
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let scene_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("inbetween scene shader"),
            source: wgpu::ShaderSource::Wgsl(SCENE_SHADER.into()),
        });
        let scene_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("inbetween scene uniforms"),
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
        let scene_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("inbetween scene uniforms"),
            size: std::mem::size_of::<SceneUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let scene_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("inbetween scene uniforms"),
            layout: &scene_bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: scene_uniforms.as_entire_binding(),
            }],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("inbetween scene"),
            bind_group_layouts: &[Some(&scene_bgl)],
            immediate_size: 0,
        });
        let blend = Some(wgpu::BlendState::ALPHA_BLENDING);
        let scene_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("inbetween scene"),
            layout: Some(&scene_layout),
            vertex: wgpu::VertexState {
                module: &scene_module,
                entry_point: Some("vs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![
                        0 => Float32x3, 1 => Uint32, 2 => Float32x4, 3 => Float32x2
                    ],
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: SCENE_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: SCENE_SAMPLES,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &scene_module,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: SCENE_COLOR_FORMAT,
                    blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });

        let composite_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("inbetween composite shader"),
            source: wgpu::ShaderSource::Wgsl(COMPOSITE_SHADER.into()),
        });
        let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("inbetween composite"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let composite_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("inbetween composite"),
                bind_group_layouts: &[Some(&composite_layout)],
                immediate_size: 0,
            });
        let composite_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("inbetween composite"),
            layout: Some(&composite_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &composite_module,
                entry_point: Some("vs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &composite_module,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let composite_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("inbetween composite uniforms"),
            size: std::mem::size_of::<CompositeUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(
            &composite_uniforms,
            0,
            bytemuck::bytes_of(&CompositeUniforms {
                target_is_srgb: u32::from(target_format.is_srgb()),
                _pad: [0; 3],
            }),
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("inbetween composite"),
            ..Default::default()
        });
        let vertex_capacity = 4096;
        let vertex_buffer = Self::vertex_buffer(device, vertex_capacity);
        Self {
            scene_pipeline,
            scene_uniforms,
            scene_bind_group,
            vertex_buffer,
            vertex_capacity,
            composite_pipeline,
            composite_layout,
            composite_uniforms,
            sampler,
            targets: None,
        }
    }

    /// Registers the resources with egui-wgpu so that the paint callbacks find them.
    pub fn install(render_state: &egui_wgpu::RenderState) {
        let resources = Self::new(
            &render_state.device,
            &render_state.queue,
            render_state.target_format,
        );
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(resources);
    }

    fn vertex_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("inbetween scene vertices"),
            size: (capacity * std::mem::size_of::<Vertex>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn ensure_targets(&mut self, device: &wgpu::Device, size_px: [u32; 2]) {
        if self.targets.as_ref().is_some_and(|t| t.size_px == size_px) {
            return;
        }
        let extent = wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        };
        let texture = |label, samples, format, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let msaa_view = texture(
            "inbetween scene msaa",
            SCENE_SAMPLES,
            SCENE_COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let resolve_view = texture(
            "inbetween scene colour",
            1,
            SCENE_COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth_view = texture(
            "inbetween scene depth",
            SCENE_SAMPLES,
            SCENE_DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let composite_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("inbetween composite"),
            layout: &self.composite_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&resolve_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.composite_uniforms.as_entire_binding(),
                },
            ],
        });
        self.targets = Some(Targets {
            size_px,
            msaa_view,
            resolve_view,
            depth_view,
            composite_bind_group,
        });
    }
}

impl CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &ScreenDescriptor,
        egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = callback_resources.get_mut::<ViewportResources>() else {
            return Vec::new();
        };
        let size_px = [self.size_px[0].max(1), self.size_px[1].max(1)];
        res.ensure_targets(device, size_px);
        if self.vertices.len() > res.vertex_capacity {
            res.vertex_capacity = self.vertices.len().next_power_of_two();
            res.vertex_buffer = ViewportResources::vertex_buffer(device, res.vertex_capacity);
        }
        queue.write_buffer(
            &res.scene_uniforms,
            0,
            bytemuck::bytes_of(&SceneUniforms {
                clip_from_world: self.clip_from_world.to_cols_array_2d(),
            }),
        );
        if !self.vertices.is_empty() {
            queue.write_buffer(&res.vertex_buffer, 0, bytemuck::cast_slice(&self.vertices));
        }
        let Some(targets) = res.targets.as_ref() else {
            return Vec::new();
        };
        let [r, g, b] = self.background.map(f64::from);
        let mut pass = egui_encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("inbetween scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.msaa_view,
                depth_slice: None,
                resolve_target: Some(&targets.resolve_view),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Discard,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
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
        if !self.vertices.is_empty() {
            pass.set_pipeline(&res.scene_pipeline);
            pass.set_bind_group(0, &res.scene_bind_group, &[]);
            pass.set_vertex_buffer(0, res.vertex_buffer.slice(..));
            #[allow(clippy::cast_possible_truncation)]
            pass.draw(0..self.vertices.len() as u32, 0..1);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: eframe::egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &CallbackResources,
    ) {
        let Some(res) = callback_resources.get::<ViewportResources>() else {
            return;
        };
        let Some(targets) = res.targets.as_ref() else {
            return;
        };
        render_pass.set_pipeline(&res.composite_pipeline);
        render_pass.set_bind_group(0, &targets.composite_bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}
