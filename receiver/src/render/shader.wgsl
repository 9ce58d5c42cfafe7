// The avatar's shading: smooth normals from the CPU, a warm key light from the upper
// left, a cool fill from the right, a sky/ground ambient, wrapped diffuse for skin
// (a cheap stand-in for subsurface scattering) and Blinn-Phong highlights.

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    key_dir: vec4<f32>,
    key_color: vec4<f32>,
    fill_dir: vec4<f32>,
    fill_color: vec4<f32>,
    ambient: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) albedo_spec: vec4<f32>,
    @location(3) shine_wrap: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) albedo_spec: vec4<f32>,
    @location(3) shine_wrap: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = g.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.albedo_spec = v.albedo_spec;
    out.shine_wrap = v.shine_wrap;
    return out;
}

fn diffuse(n: vec3<f32>, l: vec3<f32>, wrap: f32) -> f32 {
    return max((dot(n, l) + wrap) / (1.0 + wrap), 0.0);
}

fn highlight(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    let h = normalize(l + v);
    return pow(max(dot(n, h), 0.0), shininess) * step(0.0, dot(n, l));
}

@fragment
fn fs_main(i: VertexOut) -> @location(0) vec4<f32> {
    let v = normalize(g.eye.xyz - i.world);
    var n = i.normal;
    if (dot(n, n) < 1e-12) {
        n = v;
    }
    n = normalize(n);
    // Two-sided: the inside of the mouth is seen from within.
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    let albedo = i.albedo_spec.rgb;
    let spec = i.albedo_spec.a;
    let shininess = i.shine_wrap.x;
    let wrap = i.shine_wrap.y;
    let kl = normalize(g.key_dir.xyz);
    let fl = normalize(g.fill_dir.xyz);
    // Model y points down: the sky is -y.
    let sky = 0.5 - 0.5 * n.y;
    let ambient = g.ambient.rgb * (0.6 + 0.4 * sky);
    let light = ambient
        + g.key_color.rgb * diffuse(n, kl, wrap)
        + g.fill_color.rgb * diffuse(n, fl, wrap);
    let shine = spec * (g.key_color.rgb * highlight(n, kl, v, shininess)
        + 0.5 * g.fill_color.rgb * highlight(n, fl, v, shininess));
    let c = albedo * light + shine;
    return vec4<f32>(c, 1.0);
}
