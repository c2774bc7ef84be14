// Textured mesh rasterization for `render`: one draw per view, both faces drawn.
// Colours are linear inside the shader; the sRGB texture and target formats convert.

struct View {
    view_proj: mat4x4<f32>,
    // xyz: unit direction toward the light (world space).
    light_dir: vec4<f32>,
    // rgb: base-colour factor (linear).
    base_color: vec4<f32>,
    // x: 1 for Lambert lighting, 0 for unlit; y: ambient fraction.
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;
@group(0) @binding(1) var albedo_tex: texture_2d<f32>;
@group(0) @binding(2) var albedo_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) st: vec2<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = view.view_proj * vec4<f32>(v.position, 1.0);
    o.normal = v.normal;
    // Mesh UVs have v up; texture rows grow downwards.
    o.st = vec2<f32>(v.uv.x, 1.0 - v.uv.y);
    return o;
}

@fragment
fn fs_main(i: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let albedo = textureSample(albedo_tex, albedo_sampler, i.st).rgb * view.base_color.rgb;
    if view.params.x < 0.5 {
        return vec4<f32>(albedo, 1.0);
    }
    // Open meshes show their inside: a back face is lit as the surface seen from that side.
    var n = normalize(i.normal);
    if !front {
        n = -n;
    }
    let diffuse = max(dot(n, view.light_dir.xyz), 0.0);
    let ambient = view.params.y;
    return vec4<f32>(albedo * (ambient + (1.0 - ambient) * diffuse), 1.0);
}
