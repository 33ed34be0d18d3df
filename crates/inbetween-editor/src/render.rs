//! The viewport's GPU side: a wgpu paint callback that renders the scene into its own colour
//! and depth targets and then composites that image into egui's pass (rerun's way).
//!
//! How it works: the UI builds a list of [`Vertex`] triangles (camera-facing quads for bones,
//! grid lines, joints and points, see `viewport.rs`) and a `clip_from_world` matrix.
//! [`ViewportCallback::prepare`] uploads them and draws them, depth-tested and 4× multisampled,
//! into an offscreen texture the size of the viewport; [`ViewportCallback::paint`] then draws
//! one full-screen triangle that samples that texture inside egui's own render pass, so egui's
//! pass settings (no depth buffer, one sample) never matter.

use std::collections::HashMap;
use std::sync::Arc;

use eframe::egui_wgpu::{self, CallbackResources, CallbackTrait, ScreenDescriptor, wgpu};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use super::backend::{CharacterMesh, MAX_SKIN_JOINTS};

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

/// A skinned mesh to draw this frame: the mesh (uploaded once) and this frame's joint matrices.
pub struct MeshDraw {
    pub mesh: Arc<CharacterMesh>,
    /// `pose(j) · rest(j)⁻¹` per skeleton joint (at most [`MAX_SKIN_JOINTS`]).
    pub joint_matrices: Vec<Mat4>,
    /// See-through (bones show inside), else opaque.
    pub xray: bool,
}

/// What one frame of one viewport draws.
pub struct ViewportCallback {
    /// Which viewport this is (the A/B view has two): each has its own targets and buffers.
    pub slot: u32,
    pub clip_from_world: Mat4,
    pub eye: Vec3,
    pub vertices: Vec<Vertex>,
    /// The first this many vertices (grid, axes, shadow) are drawn before the mesh, the rest
    /// (bones, joints, points, ghosts) after it.
    pub ground_vertices: usize,
    pub mesh: Option<MeshDraw>,
    /// Size of the viewport in physical pixels.
    pub size_px: [u32; 2],
    pub background: [f32; 3],
}

/// One vertex of a skinned mesh, in the rest pose.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct MeshVertex {
    pos: [f32; 3],
    normal: [f32; 3],
    joints: [u16; 4],
    weights: [f32; 4],
    /// Linear RGBA.
    color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshUniforms {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    /// x: opacity.
    params: [f32; 4],
}

/// Colour of a mesh that has a texture the viewport does not draw (linear).
const UNTEXTURED_SKIN: [f32; 4] = [0.55, 0.50, 0.45, 1.0];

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

/// What each viewport has of its own.
struct Slot {
    targets: Option<Targets>,
    scene_uniforms: wgpu::Buffer,
    scene_bind_group: wgpu::BindGroup,
    vertex_buffer: wgpu::Buffer,
    vertex_capacity: usize,
    mesh_uniforms: wgpu::Buffer,
    joint_buffer: wgpu::Buffer,
    mesh_bind_group: wgpu::BindGroup,
}

/// A mesh on the GPU, all primitives in one vertex and one index buffer.
struct GpuMesh {
    /// Which [`CharacterMesh`] it is (its address and size).
    key: (usize, usize),
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// GPU objects that live as long as the app (stored in egui-wgpu's callback resources).
pub struct ViewportResources {
    scene_pipeline: wgpu::RenderPipeline,
    scene_bgl: wgpu::BindGroupLayout,
    mesh_opaque: wgpu::RenderPipeline,
    mesh_xray: wgpu::RenderPipeline,
    mesh_bgl: wgpu::BindGroupLayout,
    composite_pipeline: wgpu::RenderPipeline,
    composite_layout: wgpu::BindGroupLayout,
    composite_uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    slots: HashMap<u32, Slot>,
    mesh: Option<GpuMesh>,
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

const MESH_SHADER: &str = r"
struct Uniforms { clip_from_world: mat4x4<f32>, eye: vec4<f32>, params: vec4<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var<uniform> joints: array<mat4x4<f32>, 256>;

struct VIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) joints: vec4<u32>,
    @location(3) weights: vec4<f32>,
    @location(4) color: vec4<f32>,
};
struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

// Linear blend skinning.
@vertex fn vs_main(v: VIn) -> VOut {
    let m = joints[v.joints.x] * v.weights.x + joints[v.joints.y] * v.weights.y
          + joints[v.joints.z] * v.weights.z + joints[v.joints.w] * v.weights.w;
    let world = m * vec4<f32>(v.pos, 1.0);
    var o: VOut;
    o.clip = u.clip_from_world * vec4<f32>(world.xyz, 1.0);
    o.world = world.xyz;
    o.normal = (m * vec4<f32>(v.normal, 0.0)).xyz;
    o.color = v.color;
    return o;
}

@fragment fn fs_main(v: VOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(v.normal);
    if (!front) { n = -n; }
    let to_eye = normalize(u.eye.xyz - v.world);
    let key = normalize(vec3<f32>(0.45, 0.8, 0.4));
    let fill = normalize(vec3<f32>(-0.6, 0.3, -0.5));
    let diffuse = 0.75 * max(dot(n, key), 0.0) + 0.2 * max(dot(n, fill), 0.0);
    let sky = mix(0.16, 0.34, 0.5 + 0.5 * n.y);
    let rim = 0.22 * pow(1.0 - max(dot(n, to_eye), 0.0), 3.0);
    let lit = v.color.rgb * (sky + diffuse) + vec3<f32>(rim);
    // The scene texture holds gamma-space colours, as egui's.
    let gamma = pow(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2));
    return vec4<f32>(gamma, v.color.a * u.params.x);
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

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A pipeline into the offscreen scene targets.
struct ScenePipeline<'a> {
    label: &'a str,
    module: &'a wgpu::ShaderModule,
    layout: &'a wgpu::PipelineLayout,
    buffer: wgpu::VertexBufferLayout<'a>,
    cull_mode: Option<wgpu::Face>,
    depth_write: bool,
}

impl ScenePipeline<'_> {
    fn create(self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(self.label),
            layout: Some(self.layout),
            vertex: wgpu::VertexState {
                module: self.module,
                entry_point: Some("vs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[Some(self.buffer)],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: self.cull_mode,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: SCENE_DEPTH_FORMAT,
                depth_write_enabled: Some(self.depth_write),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: SCENE_SAMPLES,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: self.module,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: SCENE_COLOR_FORMAT,
                    blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }
}

impl ViewportResources {
    /// Creates the pipelines; `target_format` is egui's render target format.
    #[must_use]
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let (scene_pipeline, scene_bgl) = scene_pipeline(device);
        let (mesh_opaque, mesh_xray, mesh_bgl) = mesh_pipelines(device);
        let (composite_pipeline, composite_layout) = composite_pipeline(device, target_format);
        let composite_uniforms = composite_uniforms(device, queue, target_format);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("inbetween composite"),
            ..Default::default()
        });
        Self {
            scene_pipeline,
            scene_bgl,
            mesh_opaque,
            mesh_xray,
            mesh_bgl,
            composite_pipeline,
            composite_layout,
            composite_uniforms,
            sampler,
            slots: HashMap::new(),
            mesh: None,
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

    fn new_slot(&self, device: &wgpu::Device) -> Slot {
        let scene_uniforms = uniform_buffer(
            device,
            "inbetween scene uniforms",
            std::mem::size_of::<SceneUniforms>(),
        );
        let scene_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("inbetween scene uniforms"),
            layout: &self.scene_bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: scene_uniforms.as_entire_binding(),
            }],
        });
        let mesh_uniforms = uniform_buffer(
            device,
            "inbetween mesh uniforms",
            std::mem::size_of::<MeshUniforms>(),
        );
        let joint_buffer = uniform_buffer(
            device,
            "inbetween joint matrices",
            MAX_SKIN_JOINTS * std::mem::size_of::<Mat4>(),
        );
        let mesh_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("inbetween mesh uniforms"),
            layout: &self.mesh_bgl,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: mesh_uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: joint_buffer.as_entire_binding(),
                },
            ],
        });
        let vertex_capacity = 4096;
        Slot {
            targets: None,
            scene_uniforms,
            scene_bind_group,
            vertex_buffer: Self::vertex_buffer(device, vertex_capacity),
            vertex_capacity,
            mesh_uniforms,
            joint_buffer,
            mesh_bind_group,
        }
    }

    fn targets(&self, device: &wgpu::Device, size_px: [u32; 2]) -> Targets {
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
        Targets {
            size_px,
            msaa_view,
            resolve_view,
            depth_view,
            composite_bind_group,
        }
    }

    /// Uploads `mesh` unless it is the one already on the GPU.
    fn ensure_mesh(&mut self, device: &wgpu::Device, mesh: &Arc<CharacterMesh>) {
        let key = (Arc::as_ptr(mesh) as usize, mesh.vertex_count());
        if self.mesh.as_ref().is_some_and(|m| m.key == key) {
            return;
        }
        let mut vertices = Vec::with_capacity(mesh.vertex_count());
        let mut indices = Vec::with_capacity(mesh.triangle_count() * 3);
        for p in &mesh.primitives {
            let base = vertices.len() as u32;
            let color = if p.textured && p.base_color[..3].iter().all(|&c| c > 0.99) {
                UNTEXTURED_SKIN
            } else {
                p.base_color
            };
            vertices.extend((0..p.positions.len()).map(|v| MeshVertex {
                pos: p.positions[v].to_array(),
                normal: p.normals[v].to_array(),
                joints: p.joints[v],
                weights: p.weights[v],
                color,
            }));
            indices.extend(p.indices.iter().map(|i| i + base));
        }
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("inbetween mesh vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_count = indices.len() as u32;
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("inbetween mesh indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        self.mesh = Some(GpuMesh {
            key,
            vertices,
            indices,
            index_count,
        });
    }
}

/// The scene pipeline and its uniforms' layout.
fn scene_pipeline(device: &wgpu::Device) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let scene_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("inbetween scene shader"),
        source: wgpu::ShaderSource::Wgsl(SCENE_SHADER.into()),
    });
    let scene_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("inbetween scene uniforms"),
        entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX)],
    });
    let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("inbetween scene"),
        bind_group_layouts: &[Some(&scene_bgl)],
        immediate_size: 0,
    });
    let scene_pipeline = ScenePipeline {
        label: "inbetween scene",
        module: &scene_module,
        layout: &scene_layout,
        buffer: wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![
                0 => Float32x3, 1 => Uint32, 2 => Float32x4, 3 => Float32x2
            ],
        },
        cull_mode: None,
        depth_write: true,
    }
    .create(device);
    (scene_pipeline, scene_bgl)
}

/// The mesh pipelines, opaque and see-through, and their uniforms' layout.
fn mesh_pipelines(
    device: &wgpu::Device,
) -> (
    wgpu::RenderPipeline,
    wgpu::RenderPipeline,
    wgpu::BindGroupLayout,
) {
    let mesh_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("inbetween mesh shader"),
        source: wgpu::ShaderSource::Wgsl(MESH_SHADER.into()),
    });
    let mesh_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("inbetween mesh uniforms"),
        entries: &[
            uniform_entry(0, wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT),
            uniform_entry(1, wgpu::ShaderStages::VERTEX),
        ],
    });
    let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("inbetween mesh"),
        bind_group_layouts: &[Some(&mesh_bgl)],
        immediate_size: 0,
    });
    let mesh_attributes = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 2 => Uint16x4, 3 => Float32x4, 4 => Float32x4
    ];
    let mesh_pipeline = |label, cull_mode, depth_write| {
        ScenePipeline {
            label,
            module: &mesh_module,
            layout: &mesh_layout,
            buffer: wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &mesh_attributes,
            },
            cull_mode,
            depth_write,
        }
        .create(device)
    };
    // Opaque: both sides (glTF materials may be double-sided); see-through: front faces
    // only and no depth writes, so that the bones drawn after it show inside.
    let mesh_opaque = mesh_pipeline("inbetween mesh", None, true);
    let mesh_xray = mesh_pipeline("inbetween mesh x-ray", Some(wgpu::Face::Back), false);
    (mesh_opaque, mesh_xray, mesh_bgl)
}

/// The composite pipeline, drawing into egui's target format, and its bind group layout.
fn composite_pipeline(
    device: &wgpu::Device,
    target_format: wgpu::TextureFormat,
) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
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
            uniform_entry(2, wgpu::ShaderStages::FRAGMENT),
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
    (composite_pipeline, composite_layout)
}

/// The composite pass's uniforms, written once: whether egui's target is sRGB.
fn composite_uniforms(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    target_format: wgpu::TextureFormat,
) -> wgpu::Buffer {
    let composite_uniforms = uniform_buffer(
        device,
        "inbetween composite uniforms",
        std::mem::size_of::<CompositeUniforms>(),
    );
    queue.write_buffer(
        &composite_uniforms,
        0,
        bytemuck::bytes_of(&CompositeUniforms {
            target_is_srgb: u32::from(target_format.is_srgb()),
            _pad: [0; 3],
        }),
    );
    composite_uniforms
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
        if !res.slots.contains_key(&self.slot) {
            let slot = res.new_slot(device);
            res.slots.insert(self.slot, slot);
        }
        if res.slots[&self.slot]
            .targets
            .as_ref()
            .is_none_or(|t| t.size_px != size_px)
        {
            let targets = res.targets(device, size_px);
            if let Some(slot) = res.slots.get_mut(&self.slot) {
                slot.targets = Some(targets);
            }
        }
        let mesh = self
            .mesh
            .as_ref()
            .filter(|m| !m.mesh.is_empty() && m.joint_matrices.len() <= MAX_SKIN_JOINTS);
        if let Some(m) = mesh {
            res.ensure_mesh(device, &m.mesh);
        }
        let res = &mut *res;
        let Some(slot) = res.slots.get_mut(&self.slot) else {
            return Vec::new();
        };
        if self.vertices.len() > slot.vertex_capacity {
            slot.vertex_capacity = self.vertices.len().next_power_of_two();
            slot.vertex_buffer = ViewportResources::vertex_buffer(device, slot.vertex_capacity);
        }
        queue.write_buffer(
            &slot.scene_uniforms,
            0,
            bytemuck::bytes_of(&SceneUniforms {
                clip_from_world: self.clip_from_world.to_cols_array_2d(),
            }),
        );
        if !self.vertices.is_empty() {
            queue.write_buffer(&slot.vertex_buffer, 0, bytemuck::cast_slice(&self.vertices));
        }
        if let Some(m) = mesh {
            queue.write_buffer(
                &slot.mesh_uniforms,
                0,
                bytemuck::bytes_of(&MeshUniforms {
                    clip_from_world: self.clip_from_world.to_cols_array_2d(),
                    eye: self.eye.extend(1.0).to_array(),
                    params: [if m.xray { 0.35 } else { 1.0 }, 0.0, 0.0, 0.0],
                }),
            );
            let matrices: Vec<[f32; 16]> =
                m.joint_matrices.iter().map(Mat4::to_cols_array).collect();
            queue.write_buffer(&slot.joint_buffer, 0, bytemuck::cast_slice(&matrices));
        }
        let Some(targets) = slot.targets.as_ref() else {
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
        let (ground, total) = (
            self.ground_vertices.min(self.vertices.len()) as u32,
            self.vertices.len() as u32,
        );
        let scene = |pass: &mut wgpu::RenderPass<'_>, range: std::ops::Range<u32>| {
            if !range.is_empty() {
                pass.set_pipeline(&res.scene_pipeline);
                pass.set_bind_group(0, &slot.scene_bind_group, &[]);
                pass.set_vertex_buffer(0, slot.vertex_buffer.slice(..));
                pass.draw(range, 0..1);
            }
        };
        scene(&mut pass, 0..ground);
        if let (Some(m), Some(gpu)) = (mesh, res.mesh.as_ref()) {
            pass.set_pipeline(if m.xray {
                &res.mesh_xray
            } else {
                &res.mesh_opaque
            });
            pass.set_bind_group(0, &slot.mesh_bind_group, &[]);
            pass.set_vertex_buffer(0, gpu.vertices.slice(..));
            pass.set_index_buffer(gpu.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..gpu.index_count, 0, 0..1);
        }
        scene(&mut pass, ground..total);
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
        let Some(targets) = res.slots.get(&self.slot).and_then(|s| s.targets.as_ref()) else {
            return;
        };
        render_pass.set_pipeline(&res.composite_pipeline);
        render_pass.set_bind_group(0, &targets.composite_bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}
