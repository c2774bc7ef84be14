// The element-wise passes of the GPU engine, one entry point each. Every pass runs 256
// threads per workgroup over a 2D grid of workgroups (index = (y · num_workgroups.x + x) · 256
// + thread), so that any size fits the 65535-per-dimension limit.

struct Params {
    len: u32, c: u32, bgr: u32, pad0: u32,
    f0: f32, f1: f32, f2: f32, f3: f32,
    f4: f32, f5: f32, f6: f32, f7: f32,
    pad1: u32, pad2: u32, pad3: u32, pad4: u32,
}
@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> src: array<f32>;
@group(0) @binding(2) var<storage, read> aux: array<f32>;
@group(0) @binding(3) var<storage, read> offsets: array<u32>;
@group(0) @binding(4) var<storage, read> index: array<u32>;
@group(0) @binding(5) var<storage, read_write> dst: array<f32>;
@group(0) @binding(6) var<storage, read_write> dst2: array<f32>;
@group(0) @binding(7) var<storage, read_write> dst3: array<f32>;

fn at(wid: vec3<u32>, nwg: vec3<u32>, li: u32) -> u32 {
    return (wid.y * nwg.x + wid.x) * 256u + li;
}

// RGB in [0,1] → network input: dst[i, ch] = src[i, ch'] · scale[ch] + offset[ch] with ch' the
// BGR swap when `bgr` (f0..f2: scale, f3..f5: offset).
@compute @workgroup_size(256, 1, 1)
fn preprocess(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let e = at(wid, nwg, li);
    if (e >= p.len) {
        return;
    }
    let ch = e % 3u;
    var s = ch;
    if (p.bgr != 0u) {
        s = 2u - ch;
    }
    let scale = array<f32, 3>(p.f0, p.f1, p.f2);
    let offset = array<f32, 3>(p.f3, p.f4, p.f5);
    st_dst(e, ld_src(e - ch + s) * scale[ch] + offset[ch]);
}

// The gradient through `preprocess`: d/d(RGB) from d/d(network input).
@compute @workgroup_size(256, 1, 1)
fn preprocess_backward(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let e = at(wid, nwg, li);
    if (e >= p.len) {
        return;
    }
    let ch = e % 3u;
    var s = ch;
    if (p.bgr != 0u) {
        s = 2u - ch;
    }
    let scale = array<f32, 3>(p.f0, p.f1, p.f2);
    st_dst(e, ld_src(e - ch + s) * scale[s]);
}

// Group average pooling: dst[g, ch] = mean of src[member, ch] over the group's members
// (CSR `offsets` over `index` = members), summed in member order.
@compute @workgroup_size(256, 1, 1)
fn pool_forward(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let e = at(wid, nwg, li);
    if (e >= p.len) {
        return;
    }
    let g = e / p.c;
    let ch = e % p.c;
    let b = ld_offsets(g);
    let end = ld_offsets(g + 1u);
    var s = 0.0;
    for (var q = b; q < end; q++) {
        s += ld_src(ld_index(q) * p.c + ch);
    }
    st_dst(e, s * (1.0 / f32(end - b)));
}

// Its gradient through group_of (`index`): dst[i, ch] = src[group_of[i], ch] / |group|.
@compute @workgroup_size(256, 1, 1)
fn pool_backward(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let e = at(wid, nwg, li);
    if (e >= p.len) {
        return;
    }
    let i = e / p.c;
    let ch = e % p.c;
    let g = ld_index(i);
    let inv = 1.0 / f32(ld_offsets(g + 1u) - ld_offsets(g));
    st_dst(e, inv * ld_src(g * p.c + ch));
}

// ReLU mask of the backward pass: the gradient vanishes where the output was not positive
// (`aux` = the conv's output, `dst` = its gradient, in place).
@compute @workgroup_size(256, 1, 1)
fn relu_mask(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let e = at(wid, nwg, li);
    if (e >= p.len) {
        return;
    }
    if (ld_aux(e) <= 0.0) {
        st_dst(e, 0.0);
    }
}

// Adam (Keras form, as synth::adam::Adam::step) + clamp: src = gradient, dst = texels,
// dst2 = m, dst3 = v; f0 = lr_t, f1 = β1, f2 = 1 − β1, f3 = β2, f4 = 1 − β2, f5 = ε,
// f6..f7 = the clamp box.
@compute @workgroup_size(256, 1, 1)
fn adam(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let e = at(wid, nwg, li);
    if (e >= p.len) {
        return;
    }
    let g = ld_src(e);
    let m = p.f1 * ld_dst2(e) + p.f2 * g;
    let v = p.f3 * ld_dst3(e) + p.f4 * g * g;
    st_dst2(e, m);
    st_dst3(e, v);
    st_dst(e, clamp(ld_dst(e) - p.f0 * m / (sqrt(v) + p.f5), p.f6, p.f7));
}
