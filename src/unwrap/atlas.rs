//! Charting and parameterization with xatlas, then packing for one target resolution with
//! [`super::pack`] (see there why not xatlas's packer).
//!
//! xatlas computes charts and parameterizes them; one quick xatlas packing (resizable atlas)
//! gives each chart's parameterization as a similarity-transformed copy, which is all we take
//! from it. Every packing is then checked with the touch rule of [`crate::mesh::raster`] (stricter
//! than the coverage rule of used texels): no texel may be touched by two charts, and charts keep at least `padding` free texels apart.

use super::ffi;
use super::pack::{self, Chart};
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
    /// Texel density of the packing, in texels per world unit.
    pub texels_per_unit: f64,
    /// Packings tried by the density search.
    pub pack_tries: usize,
    /// Faces xatlas left out of every chart (attached to a neighbour's chart, see below).
    pub unassigned_faces: usize,
    /// Faces split off their xatlas chart because their parameterization folded over it.
    pub folded_faces: usize,
    /// Charts added by cutting charts whose scale varied more than
    /// [`super::stretch::MAX_SCALE_RATIO`] ([`super::stretch`]).
    pub scale_split_charts: usize,
    /// Seconds inside xatlas (charts, parameterization and its quick packing).
    pub seconds_xatlas: f64,
    /// Seconds packing (our packer).
    pub seconds_pack: f64,
}

/// Charts of a mesh as xatlas makes them: per face its chart and its corners' coordinates in
/// the chart's (similarity-transformed) parameterization.
pub struct XatlasCharts {
    pub face_chart: Vec<u32>,
    pub face_uv: Vec<[DVec2; 3]>,
    pub charts: usize,
    pub unassigned_faces: usize,
}

pub use super::ffi::ChartOptions;

/// Run xatlas's charting and parameterization on `mesh` (its own UVs are ignored) with the
/// chart options unwrap uses ([`chart_options`]).
pub fn xatlas_charts(mesh: &Mesh) -> Result<XatlasCharts> {
    xatlas_charts_with(mesh, chart_options())
}

/// The xatlas chart options of unwrap: xatlas's defaults, as the reference implementation.
/// (`maxThreshold` 1.0 instead of 2.0 cut the mean area distortion of rocker-arm from 11.3 to
/// 1.4 and of spot from 6.8 to 1.6, but made the bunny's charting 2.6× slower.)
pub fn chart_options() -> ChartOptions {
    ChartOptions::default()
}

/// [`xatlas_charts`] with explicit chart options.
pub fn xatlas_charts_with(mesh: &Mesh, options: ChartOptions) -> Result<XatlasCharts> {
    let positions: Vec<[f32; 3]> =
        mesh.positions.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let atlas = ffi::AtlasHandle::new().ok_or_else(|| Error::Internal("xatlas could not create an atlas".into()))?;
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
    // A quick packing into a resizable atlas: only the per-chart coordinates are used.
    let quick = ffi::PackOptions {
        attempts: 64,
        texelsPerUnit: 0.0,
        resolution: 0,
        maxChartSize: 1 << 14,
        blockAlign: false,
        conservative: false,
        padding: 0,
    };
    // SAFETY: the atlas is live; decl points at buffers that outlive the call (xatlas copies
    // them). SetPrint(null) silences xatlas, which would otherwise printf warnings to stdout.
    unsafe {
        ffi::SetPrint(None, false);
        let err = ffi::AddMesh(atlas.0, &decl);
        if err != 0 {
            return Err(Error::Internal(format!("xatlas AddMesh failed ({err})")));
        }
        ffi::ComputeCharts(atlas.0, options, None, std::ptr::null_mut());
        ffi::ParameterizeCharts(atlas.0, None, None, std::ptr::null_mut());
        ffi::PackCharts(atlas.0, quick, None, std::ptr::null_mut());
    }
    let (out_vertices, out_indices, chart_indices) = copy_output(&atlas).map_err(Error::Internal)?;
    drop(atlas);
    let nf = mesh.triangles.len();
    if out_indices.len() != nf * 3 {
        return Err(Error::Internal(format!("xatlas returned {} indices for {nf} faces", out_indices.len())));
    }
    let mut vertex_chart = vec![u32::MAX; out_vertices.len()];
    for (c, idx) in chart_indices.iter().enumerate() {
        for &i in idx {
            if let Some(slot) = vertex_chart.get_mut(i as usize) {
                *slot = c as u32;
            }
        }
    }
    let mut face_chart = vec![u32::MAX; nf];
    let mut face_uv = vec![[DVec2::ZERO; 3]; nf];
    let mut unassigned = Vec::new();
    for f in 0..nf {
        let t = [out_indices[3 * f], out_indices[3 * f + 1], out_indices[3 * f + 2]];
        let charted = t.iter().all(|&i| (i as usize) < out_vertices.len() && vertex_chart[i as usize] != u32::MAX);
        let chart = if charted { vertex_chart[t[0] as usize] } else { u32::MAX };
        if charted && t.iter().all(|&i| vertex_chart[i as usize] == chart) {
            face_chart[f] = chart;
            face_uv[f] = t.map(|i| {
                let v = out_vertices[i as usize];
                DVec2::new(v.uv[0] as f64, v.uv[1] as f64)
            });
        } else {
            unassigned.push(f);
        }
    }
    // xatlas leaves faces it cannot chart (e.g. zero area in f32) out of every chart.
    // Collapse each onto a UV point of a charted face sharing one of its vertices, so it adds
    // no footprint of its own; give up when it has no charted neighbour.
    if !unassigned.is_empty() {
        let mut vertex_uv: Vec<Option<(DVec2, u32)>> = vec![None; mesh.positions.len()];
        for (f, t) in mesh.triangles.iter().enumerate() {
            if face_chart[f] != u32::MAX {
                for c in 0..3 {
                    vertex_uv[t[c] as usize].get_or_insert((face_uv[f][c], face_chart[f]));
                }
            }
        }
        for &f in &unassigned {
            let Some((uv, chart)) = mesh.triangles[f].iter().find_map(|&v| vertex_uv[v as usize]) else {
                return Err(Error::Internal(format!("xatlas left face {f} out of every chart")));
            };
            face_uv[f] = [uv; 3];
            face_chart[f] = chart;
        }
    }
    Ok(XatlasCharts { face_chart, face_uv, charts: chart_indices.len(), unassigned_faces: unassigned.len() })
}

/// Copy the one output mesh of a packed atlas: its vertices, its indices and each chart's
/// vertex indices.
fn copy_output(atlas: &ffi::AtlasHandle) -> std::result::Result<(Vec<ffi::Vertex>, Vec<u32>, Vec<Vec<u32>>), String> {
    // SAFETY: after PackCharts the atlas holds `meshCount` (= 1) output meshes whose arrays
    // have the stated lengths (null when empty, which `ffi::array` turns into empty slices);
    // everything is copied out while the atlas is alive and not modified.
    unsafe {
        let a = &*atlas.0;
        let meshes = ffi::array(a.meshes, a.meshCount)?;
        let [m] = meshes else {
            return Err(format!("xatlas produced {} output meshes for one input", meshes.len()));
        };
        let vertices = ffi::array(m.vertexArray, m.vertexCount)?.to_vec();
        let indices = ffi::array(m.indexArray, m.indexCount)?.to_vec();
        let charts = ffi::array(m.chartArray, m.chartCount)?
            .iter()
            .map(|c| ffi::array(c.indexArray, c.indexCount).map(<[u32]>::to_vec))
            .collect::<std::result::Result<Vec<_>, String>>()?;
        Ok((vertices, indices, charts))
    }
}

/// Chart, parameterize and pack `mesh` for `params`.
pub fn pack(mesh: &Mesh, params: PackParams) -> Result<Packed> {
    let t0 = Instant::now();
    let xc = xatlas_charts(mesh)?;
    let mut packed = pack_charts(mesh, &xc, params)?;
    packed.seconds_xatlas = t0.elapsed().as_secs_f64() - packed.seconds_pack;
    Ok(packed)
}

/// Pack charts that xatlas made (see [`xatlas_charts`]) for `params`, each cut to keep its
/// scale within [`super::stretch::MAX_SCALE_RATIO`].
pub fn pack_charts(mesh: &Mesh, xc: &XatlasCharts, params: PackParams) -> Result<Packed> {
    pack_charts_with(mesh, xc, params, super::stretch::MAX_SCALE_RATIO)
}

/// [`pack_charts`] with another bound on the scale ratio inside a chart (infinite: charts are
/// not cut, unwrap before format 4).
pub fn pack_charts_with(mesh: &Mesh, xc: &XatlasCharts, params: PackParams, max_scale_ratio: f64) -> Result<Packed> {
    let seconds_xatlas = 0.0;
    let t1 = Instant::now();
    let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); xc.charts];
    for (f, &c) in xc.face_chart.iter().enumerate() {
        faces_of[c as usize].push(f as u32);
    }
    // Charts that xatlas reported but that kept no face are dropped; renumber densely.
    let mut charts = Vec::new();
    let mut face_chart = vec![0u32; mesh.triangles.len()];
    // A face whose parameterization is mirrored against the rest of its chart is a fold: its
    // texels would also belong to the faces it folds over. Such faces become charts of their
    // own, laid flat without distortion.
    let mut folded = 0usize;
    let mut singles: Vec<Vec<u32>> = Vec::new();
    for faces in faces_of.iter_mut() {
        let signed = |f: u32| {
            let [a, b, c] = xc.face_uv[f as usize];
            (b - a).perp_dot(c - a)
        };
        let total: f64 = faces.iter().map(|&f| signed(f)).sum();
        let (keep, fold): (Vec<u32>, Vec<u32>) = faces.iter().partition(|&&f| signed(f) * total >= 0.0);
        folded += fold.len();
        *faces = keep;
        singles.extend(fold.into_iter().map(|f| vec![f]));
    }
    // Charts whose scale varies beyond the bound are cut into pieces that keep it
    // ([`super::stretch`]).
    let links = mesh.topology().links;
    let before = faces_of.iter().filter(|f| !f.is_empty()).count();
    let faces_of: Vec<Vec<u32>> = faces_of
        .iter()
        .flat_map(|faces| super::stretch::split_chart(mesh, &links, &xc.face_chart, &xc.face_uv, faces, max_scale_ratio))
        .filter(|f| !f.is_empty())
        .collect();
    let scale_split = faces_of.len() - before;
    // A chart of one face is laid flat like a fold (a sliver cut off a chart would keep its
    // sheared map; xatlas's own one-face charts are flat already, up to a similarity).
    let (mut faces_of, lone): (Vec<Vec<u32>>, Vec<Vec<u32>>) = faces_of.into_iter().partition(|f| f.len() > 1);
    singles.extend(lone);
    let mut face_uv = xc.face_uv.clone();
    for single in &singles {
        let f = single[0] as usize;
        let [a, b, c] = mesh.corners(f);
        let (e1, e2) = (b - a, c - a);
        let l1 = e1.length();
        let x2 = DVec2::new(e2.dot(e1) / l1, e1.cross(e2).length() / l1);
        face_uv[f] = [DVec2::ZERO, DVec2::new(l1, 0.0), x2];
    }
    faces_of.extend(singles);
    for faces in faces_of.into_iter().filter(|f| !f.is_empty()) {
        for &f in &faces {
            face_chart[f as usize] = charts.len() as u32;
        }
        let uv = faces.iter().map(|&f| face_uv[f as usize]).collect();
        charts.push(Chart::new(mesh, faces, uv));
    }
    let packing = pack::pack(mesh, &charts, params.resolution, params.padding)?;
    // Corners of one chart that share a welded vertex share a UV index; seams split them.
    let mut uvs = Vec::new();
    let mut uv_triangles = vec![[0u32; 3]; mesh.triangles.len()];
    // (A vertex where a chart touches itself keeps one UV per distinct position.)
    let mut index: std::collections::HashMap<(u32, u32, [u64; 2]), u32> = Default::default();
    for (f, t) in mesh.triangles.iter().enumerate() {
        for c in 0..3 {
            let q = packing.face_uvs[f][c];
            let key = (face_chart[f], t[c], [q.x.to_bits(), q.y.to_bits()]);
            let id = *index.entry(key).or_insert_with(|| {
                uvs.push(packing.face_uvs[f][c]);
                (uvs.len() - 1) as u32
            });
            uv_triangles[f][c] = id;
        }
    }
    let check = check_packing(&uvs, &uv_triangles, &face_chart, params.resolution, params.padding);
    if !check.ok() {
        return Err(Error::Internal(format!("packing failed its own check: {check:?}")));
    }
    Ok(Packed {
        uvs,
        uv_triangles,
        face_chart,
        charts: charts.len(),
        texels_per_unit: packing.density,
        pack_tries: packing.tries,
        unassigned_faces: xc.unassigned_faces,
        folded_faces: folded,
        scale_split_charts: scale_split,
        seconds_xatlas,
        seconds_pack: t1.elapsed().as_secs_f64(),
    })
}

/// What rasterizing the charts at the target resolution finds.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PackingCheck {
    /// Texels touched by at least one triangle (the touch rule; `utilization` counts used ones).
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

/// Rasterize every face with the touch rule of [`crate::mesh::raster`] at `resolution`² and check that no texel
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
