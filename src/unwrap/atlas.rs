//! Charting, parameterization and packing with xatlas, for one target resolution.
//!
//! xatlas computes and parameterizes charts once; packing is then repeated while searching the
//! largest texel density (`texelsPerUnit`) whose packing still fits one `N×N` atlas: xatlas's own
//! estimate assumes 75 % utilisation and leaves space unused. Every try is checked with our
//! coverage rule ([`crate::mesh::raster`]): no texel may be touched by two charts, and charts
//! keep at least `padding` free texels between them.

use super::ffi;
use crate::error::{Error, Result};
use crate::mesh::{raster, Mesh};
use glam::DVec2;
use std::time::Instant;

/// How to pack.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackParams {
    /// Target atlas side in texels.
    pub resolution: u32,
    /// Minimum number of free texels between two charts (0: charts may touch the same texel
    /// boundary but never share a texel).
    pub padding: u32,
}

/// A packed atlas: UVs per corner in [0,1]² (v up) and the chart of each face.
#[derive(Clone, Debug)]
pub struct Packed {
    pub uvs: Vec<DVec2>,
    pub uv_triangles: Vec<[u32; 3]>,
    pub face_chart: Vec<u32>,
    pub charts: usize,
    /// Texel density of the kept packing, in texels per world unit.
    pub texels_per_unit: f64,
    /// Fraction of the atlas xatlas itself considers used (its own rasterization).
    pub xatlas_utilization: f64,
    /// Number of PackCharts calls made by the density search.
    pub pack_tries: usize,
    /// The xatlas padding that gave the requested gap.
    pub xatlas_padding: u32,
    /// Faces xatlas left out of every chart (attached to a neighbour's chart, see below).
    pub unassigned_faces: usize,
    /// Seconds spent inside xatlas (charts + parameterization, and packing).
    pub seconds_charts: f64,
    pub seconds_pack: f64,
    /// Seconds spent checking packings with our rasterizer.
    pub seconds_check: f64,
}

/// Result of one packing try read back from xatlas.
struct Try {
    ok: bool,
    uvs: Vec<DVec2>,
    uv_triangles: Vec<[u32; 3]>,
    face_chart: Vec<u32>,
    charts: usize,
    tpu: f64,
    util: f64,
    unassigned: usize,
}

/// Chart, parameterize and pack `mesh` (positions and triangles; its own UVs are ignored).
pub fn pack(mesh: &Mesh, params: PackParams) -> Result<Packed> {
    if params.resolution < 8 {
        return Err(Error::Internal("resolution below 8 texels".into()));
    }
    let positions: Vec<[f32; 3]> =
        mesh.positions.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let atlas = ffi::AtlasHandle::new();
    let decl = ffi::MeshDecl {
        vertexCount: positions.len() as u32,
        vertexPositionData: positions.as_ptr() as *const _,
        vertexPositionStride: 12,
        vertexNormalData: std::ptr::null(),
        vertexNormalStride: 0,
        vertexUvData: std::ptr::null(),
        vertexUvStride: 0,
        indexCount: indices.len() as u32,
        indexData: indices.as_ptr() as *const _,
        indexOffset: 0,
        indexFormat: ffi::INDEX_FORMAT_UINT32,
        faceIgnoreData: std::ptr::null(),
    };
    let t0 = Instant::now();
    // SAFETY: the atlas is live; decl points at buffers that outlive the call (xatlas copies
    // them). SetPrint(null) silences xatlas, which would otherwise printf warnings to stdout.
    unsafe {
        ffi::SetPrint(None, false);
        let err = ffi::AddMesh(atlas.0, &decl);
        if err != 0 {
            return Err(Error::Internal(format!("xatlas AddMesh failed ({err})")));
        }
        ffi::ComputeCharts(atlas.0, ffi::ChartOptions::default(), None, std::ptr::null_mut());
        ffi::ParameterizeCharts(atlas.0, None, None, std::ptr::null_mut());
    }
    let seconds_charts = t0.elapsed().as_secs_f64();

    use std::cell::Cell;
    let seconds_pack = Cell::new(0.0);
    let seconds_check = Cell::new(0.0);
    let tries_made = Cell::new(0usize);
    let tries = || tries_made.get();
    let run = |tpu: f32, pad: u32| -> Try {
        let t = Instant::now();
        let opts = ffi::PackOptions {
            attempts: 4096,
            texelsPerUnit: tpu,
            resolution: params.resolution,
            maxChartSize: params.resolution,
            blockAlign: false,
            conservative: true,
            padding: pad,
        };
        // SAFETY: charts are computed and parameterized on this live atlas.
        unsafe { ffi::PackCharts(atlas.0, opts, None, std::ptr::null_mut()) };
        seconds_pack.set(seconds_pack.get() + t.elapsed().as_secs_f64());
        tries_made.set(tries_made.get() + 1);
        let t = Instant::now();
        let r = read_back(mesh, atlas.0, params);
        seconds_check.set(seconds_check.get() + t.elapsed().as_secs_f64());
        r
    };

    // Find an xatlas padding that gives the requested gap at xatlas's own density estimate.
    let mut pad = params.padding.div_ceil(2);
    let mut first = run(0.0, pad);
    let mut guard = 0;
    while !first.ok && guard < 4 {
        pad += 1;
        guard += 1;
        first = run(0.0, pad);
    }
    // xatlas's estimate may overflow one atlas; shrink until it fits.
    let mut best: Option<Try>;
    let mut lo;
    let mut hi: Option<f64> = None;
    if first.ok {
        lo = first.tpu;
        best = Some(first);
    } else {
        let mut tpu = first.tpu;
        hi = Some(tpu);
        loop {
            tpu *= 0.9;
            if tpu < 1e-12 || tries() > 60 {
                return Err(Error::Internal("xatlas could not pack the charts into one atlas".into()));
            }
            let t = run(tpu as f32, pad);
            if t.ok {
                lo = tpu;
                best = Some(t);
                break;
            }
            hi = Some(tpu);
        }
    }
    // Grow the density while it fits, then bisect to 1 %.
    const MAX_TRIES: usize = 14;
    while hi.is_none() && tries() < MAX_TRIES {
        let tpu = lo * 1.08;
        let t = run(tpu as f32, pad);
        if t.ok {
            lo = tpu;
            best = Some(t);
        } else {
            hi = Some(tpu);
        }
    }
    while let Some(h) = hi {
        if h / lo < 1.01 || tries() >= MAX_TRIES {
            break;
        }
        let tpu = (lo * h).sqrt();
        let t = run(tpu as f32, pad);
        if t.ok {
            lo = tpu;
            best = Some(t);
        } else {
            hi = Some(tpu);
        }
    }
    let best = best.expect("a fitting packing was found above");
    Ok(Packed {
        uvs: best.uvs,
        uv_triangles: best.uv_triangles,
        face_chart: best.face_chart,
        charts: best.charts,
        texels_per_unit: best.tpu,
        xatlas_utilization: best.util,
        pack_tries: tries(),
        xatlas_padding: pad,
        unassigned_faces: best.unassigned,
        seconds_charts,
        seconds_pack: seconds_pack.get(),
        seconds_check: seconds_check.get(),
    })
}

/// Read xatlas's output mesh, normalize UVs to [0,1]² with v up, and check the packing.
fn read_back(mesh: &Mesh, atlas: *mut ffi::Atlas, params: PackParams) -> Try {
    // SAFETY: after PackCharts the atlas holds `meshCount` output meshes whose arrays have the
    // stated lengths; we copy everything out before the next xatlas call.
    let (a, out_vertices, out_indices, charts) = unsafe {
        let a = &*atlas;
        let m = &*a.meshes;
        let verts = std::slice::from_raw_parts(m.vertexArray, m.vertexCount as usize).to_vec();
        let idx = std::slice::from_raw_parts(m.indexArray, m.indexCount as usize).to_vec();
        let charts: Vec<Vec<u32>> = std::slice::from_raw_parts(m.chartArray, m.chartCount as usize)
            .iter()
            .map(|c| std::slice::from_raw_parts(c.indexArray, c.indexCount as usize).to_vec())
            .collect();
        (
            (a.atlasCount, a.width, a.height, a.texelsPerUnit, if a.atlasCount > 0 { *a.utilization } else { 0.0 }),
            verts,
            idx,
            charts,
        )
    };
    let (atlas_count, width, height, tpu, util) = a;
    let nf = mesh.triangles.len();
    let mut fail = Try {
        ok: false,
        uvs: Vec::new(),
        uv_triangles: Vec::new(),
        face_chart: Vec::new(),
        charts: charts.len(),
        tpu: tpu as f64,
        util: util as f64,
        unassigned: 0,
    };
    if atlas_count != 1 || width == 0 || height == 0 || out_indices.len() != nf * 3 {
        return fail;
    }
    // Chart of each output vertex (xatlas output vertices belong to exactly one chart).
    let mut vertex_chart = vec![u32::MAX; out_vertices.len()];
    for (c, idx) in charts.iter().enumerate() {
        for &i in idx {
            if let Some(slot) = vertex_chart.get_mut(i as usize) {
                *slot = c as u32;
            }
        }
    }
    let (w, h) = (width as f64, height as f64);
    let mut uvs: Vec<DVec2> =
        out_vertices.iter().map(|v| DVec2::new(v.uv[0] as f64 / w, 1.0 - v.uv[1] as f64 / h)).collect();
    let mut uv_triangles: Vec<[u32; 3]> = out_indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let mut face_chart = vec![u32::MAX; nf];
    let mut unassigned = Vec::new();
    for (f, t) in uv_triangles.iter().enumerate() {
        let ok = t.iter().all(|&i| {
            (i as usize) < out_vertices.len()
                && out_vertices[i as usize].atlasIndex == 0
                && vertex_chart[i as usize] != u32::MAX
        });
        if ok {
            face_chart[f] = vertex_chart[t[0] as usize];
        } else {
            unassigned.push(f);
        }
    }
    // xatlas leaves faces it cannot chart (e.g. zero area in f32) out of the atlas with
    // uv (0,0). Collapse each onto a UV point of an assigned face sharing one of its vertices,
    // so it adds no footprint of its own; give up when it has no assigned neighbour.
    if !unassigned.is_empty() {
        let mut vertex_uv: Vec<Option<(u32, u32)>> = vec![None; mesh.positions.len()];
        for (f, t) in mesh.triangles.iter().enumerate() {
            if face_chart[f] != u32::MAX {
                for c in 0..3 {
                    vertex_uv[t[c] as usize].get_or_insert((uv_triangles[f][c], face_chart[f]));
                }
            }
        }
        for &f in &unassigned {
            let Some((uv, chart)) = mesh.triangles[f].iter().find_map(|&v| vertex_uv[v as usize]) else {
                return fail;
            };
            uv_triangles[f] = [uv; 3];
            face_chart[f] = chart;
        }
    }
    // Orientation: xatlas's second coordinate grows along atlas rows; choose the reading of it
    // (v up or down) under which most of the surface keeps its winding, so tangent frames
    // (T = +u, B = N × T = +v) are right-handed on most charts. Mirroring v maps the texel
    // grid onto itself, so the packing is unchanged.
    let mut signed = 0.0;
    for t in &uv_triangles {
        let [a, b, c] = t.map(|i| uvs[i as usize]);
        signed += (b - a).perp_dot(c - a);
    }
    if signed < 0.0 {
        for uv in &mut uvs {
            uv.y = 1.0 - uv.y;
        }
    }
    let check = check_packing(&uvs, &uv_triangles, &face_chart, params.resolution, params.padding);
    fail.unassigned = unassigned.len();
    if !check.ok() {
        return fail;
    }
    Try { ok: true, uvs, uv_triangles, face_chart, charts: charts.len(), tpu: tpu as f64, util: util as f64, unassigned: unassigned.len() }
}

/// What rasterizing the charts at the target resolution finds.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PackingCheck {
    /// Texels touched by at least one triangle.
    pub covered_texels: u64,
    /// Texels touched by triangles of two or more different charts.
    pub overlap_texels: u64,
    /// Covered texels within `padding` texels (Chebyshev) of a texel of another chart.
    pub padding_violations: u64,
    /// Corners outside [0,1]².
    pub outside_corners: u64,
}

impl PackingCheck {
    pub fn ok(&self) -> bool {
        self.overlap_texels == 0 && self.padding_violations == 0 && self.outside_corners == 0
    }
}

/// Rasterize every face with the shared coverage rule at `resolution`² and check that no texel
/// is shared between charts and that charts keep `padding` free texels between them.
pub fn check_packing(
    uvs: &[DVec2],
    uv_triangles: &[[u32; 3]],
    face_chart: &[u32],
    resolution: u32,
    padding: u32,
) -> PackingCheck {
    const EMPTY: u32 = u32::MAX;
    const SHARED: u32 = u32::MAX - 1;
    let n = resolution as usize;
    let mut owner = vec![EMPTY; n * n];
    let mut check = PackingCheck::default();
    check.outside_corners =
        uvs.iter().filter(|t| !(t.x >= 0.0 && t.x <= 1.0 && t.y >= 0.0 && t.y <= 1.0)).count() as u64;
    for (f, t) in uv_triangles.iter().enumerate() {
        let chart = face_chart[f];
        let tri = t.map(|i| uvs[i as usize]);
        raster::for_each_texel(tri, resolution, resolution, |x, y| {
            let o = &mut owner[y as usize * n + x as usize];
            if *o == EMPTY {
                *o = chart;
            } else if *o != chart {
                *o = SHARED;
            }
        });
    }
    check.covered_texels = owner.iter().filter(|&&o| o != EMPTY).count() as u64;
    check.overlap_texels = owner.iter().filter(|&&o| o == SHARED).count() as u64;
    if padding > 0 {
        let p = padding as i64;
        for y in 0..n as i64 {
            for x in 0..n as i64 {
                let o = owner[y as usize * n + x as usize];
                if o == EMPTY || o == SHARED {
                    continue;
                }
                'win: for yy in (y - p).max(0)..=(y + p).min(n as i64 - 1) {
                    for xx in (x - p).max(0)..=(x + p).min(n as i64 - 1) {
                        let q = owner[yy as usize * n + xx as usize];
                        if q != EMPTY && q != o {
                            check.padding_violations += 1;
                            break 'win;
                        }
                    }
                }
            }
        }
    }
    check
}

/// Charts of an existing UV layout: faces joined when they share a UV edge (two UV indices).
pub fn uv_charts(mesh: &Mesh) -> (Vec<u32>, usize) {
    let topo = crate::mesh::Topology::build(mesh.uvs.len(), &mesh.uv_triangles);
    (topo.face_component, topo.components)
}
