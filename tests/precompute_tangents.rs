//! Tangent rules (issue 13): the smooth field's singular points follow topology, the direction
//! rule follows the user's direction, noise moves the smooth field far less than the paper's,
//! and `inspect` measures roughness and singular points from the tables file.
//!
//! Meshes are generated here: an icosphere, a torus, a capsule around y, an ellipsoid, two
//! spheres in one mesh, an open prism, and the flat grid of `shapes`.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use surftex::mesh::Mesh;
use surftex::precompute::field::VertexField;
use surftex::precompute::trace::{Surface, SurfacePoint};
use surftex::precompute::{self, compute, file, frames, shapes, stage, InspectOptions, Params, TangentRule};

fn icosphere(level: u32) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<DVec3> = [
        [-1.0, t, 0.0], [1.0, t, 0.0], [-1.0, -t, 0.0], [1.0, -t, 0.0],
        [0.0, -1.0, t], [0.0, 1.0, t], [0.0, -1.0, -t], [0.0, 1.0, -t],
        [t, 0.0, -1.0], [t, 0.0, 1.0], [-t, 0.0, -1.0], [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| DVec3::from_array(*p).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::new();
        for t in &tris {
            let mut m = [0u32; 3];
            for e in 0..3 {
                let (a, b) = (t[e].min(t[(e + 1) % 3]), t[e].max(t[(e + 1) % 3]));
                m[e] = *mid.entry((a, b)).or_insert_with(|| {
                    pos.push(((pos[a as usize] + pos[b as usize]) / 2.0).normalize());
                    pos.len() as u32 - 1
                });
            }
            next.extend([[t[0], m[0], m[2]], [t[1], m[1], m[0]], [t[2], m[2], m[1]], [m[0], m[1], m[2]]]);
        }
        tris = next;
    }
    Mesh { positions: pos, triangles: tris, ..Default::default() }
}

fn torus(nu: u32, nv: u32, big: f64, small: f64) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..nv {
        for i in 0..nu {
            let (u, v) = (TAU * i as f64 / nu as f64, TAU * j as f64 / nv as f64);
            m.positions.push(DVec3::new((big + small * v.cos()) * u.cos(), (big + small * v.cos()) * u.sin(), small * v.sin()));
        }
    }
    let id = |i: u32, j: u32| (j % nv) * nu + (i % nu);
    for j in 0..nv {
        for i in 0..nu {
            m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}

/// A capsule around the y axis: a cylinder of radius r, |y| ≤ half, closed by hemispheres.
fn capsule(seg: u32, rings: u32, r: f64, half: f64) -> Mesh {
    let mut m = Mesh::default();
    // Latitude rows from the top pole to the bottom pole; the cylinder is rows of the equator.
    let mut rows: Vec<(f64, f64)> = Vec::new(); // (y, radius)
    for k in 1..rings {
        let a = PI / 2.0 * (1.0 - k as f64 / rings as f64);
        rows.push((half + r * a.sin(), r * a.cos()));
    }
    for k in 0..=4 {
        rows.push((half - 2.0 * half * k as f64 / 4.0, r));
    }
    for k in 1..rings {
        let a = PI / 2.0 * (k as f64 / rings as f64);
        rows.push((-half - r * a.sin(), r * a.cos()));
    }
    m.positions.push(DVec3::new(0.0, half + r, 0.0));
    for &(y, rad) in &rows {
        for i in 0..seg {
            let a = TAU * i as f64 / seg as f64;
            m.positions.push(DVec3::new(rad * a.cos(), y, -rad * a.sin()));
        }
    }
    m.positions.push(DVec3::new(0.0, -half - r, 0.0));
    let bottom = m.positions.len() as u32 - 1;
    let id = |row: usize, i: u32| 1 + row as u32 * seg + i % seg;
    for i in 0..seg {
        m.triangles.push([0, id(0, i), id(0, i + 1)]);
    }
    for row in 0..rows.len() - 1 {
        for i in 0..seg {
            m.triangles.push([id(row, i), id(row + 1, i), id(row + 1, i + 1)]);
            m.triangles.push([id(row, i), id(row + 1, i + 1), id(row, i + 1)]);
        }
    }
    let last = rows.len() - 1;
    for i in 0..seg {
        m.triangles.push([bottom, id(last, i + 1), id(last, i)]);
    }
    m
}

fn smooth(mesh: &Mesh, weight: f64) -> VertexField {
    let topo = mesh.topology();
    let surf = Surface::new(mesh, &topo.links);
    frames::smooth_vertex_field(mesh, &surf, &topo.links, weight)
}

/// Frames at every face centroid under `rule`.
fn face_frames(mesh: &Mesh, rule: TangentRule) -> Vec<[DVec3; 3]> {
    let topo = mesh.topology();
    let surf = Surface::new(mesh, &topo.links);
    let pts: Vec<SurfacePoint> = (0..mesh.triangles.len()).map(|f| SurfacePoint { face: f as u32, bary: [1.0 / 3.0; 3] }).collect();
    frames::frames(mesh, &surf, &pts, rule)
}

const SMOOTH: TangentRule = TangentRule::Smooth { curvature_weight: 0.0 };

#[test]
fn sphere_smooth_field_has_two_antipodal_positive_singularities() {
    let m = icosphere(3);
    let f = smooth(&m, 0.0);
    let s = f.singularities(&m);
    assert_eq!(s.iter().map(|s| s.index).sum::<i32>(), 2, "{s:?}");
    assert_eq!(s.len(), 2, "the smoothest field on a sphere has exactly two +1 points: {s:?}");
    assert!(s.iter().all(|s| s.index == 1));
    let (a, b) = (s[0].position.normalize(), s[1].position.normalize());
    assert!(a.dot(b) < -0.8, "singular points not antipodal: {a} {b}");
    assert_eq!(f.report["fallback_components"], 0);
}

#[test]
fn torus_and_open_cylinder_smooth_fields_have_no_singularity() {
    for m in [torus(48, 20, 1.0, 0.4), shapes::prism(24, 8, 0.5, 1.0)] {
        let f = smooth(&m, 0.0);
        let s = f.singularities(&m);
        assert!(s.is_empty(), "{s:?}");
        // And the interpolated field really is smooth: neighbouring faces agree closely.
        let fr = face_frames(&m, SMOOTH);
        let topo = m.topology();
        for (fa, links) in topo.links.iter().enumerate() {
            for l in links {
                if let Some((fb, _)) = l.across() {
                    let (ta, tb) = (fr[fa][0], fr[fb as usize][0]);
                    assert!(ta.dot(tb) > 0.8, "faces {fa} and {fb}: {ta} vs {tb}");
                }
            }
        }
    }
}

#[test]
fn two_bodies_each_get_their_own_field() {
    let a = icosphere(2);
    let mut m = a.clone();
    let off = a.positions.len() as u32;
    m.positions.extend(a.positions.iter().map(|p| *p * 0.5 + DVec3::new(3.0, 0.0, 0.0)));
    m.triangles.extend(a.triangles.iter().map(|t| t.map(|v| v + off)));
    let f = smooth(&m, 0.0);
    assert_eq!(f.report["components"], 2);
    let s = f.singularities(&m);
    let (left, right): (Vec<&surftex::precompute::field::Singularity>, Vec<_>) = s.iter().partition(|s| s.position.x < 1.5);
    assert_eq!((left.len(), right.len()), (2, 2), "{s:?}");
    assert!(s.iter().all(|s| s.index == 1));
}

#[test]
fn flat_grid_smooth_field_is_constant_and_inspect_sees_it() {
    let mesh = shapes::grid(12, 1.0);
    let params = Params { width: 48, height: 48, levels: 3, tangents: SMOOTH };
    let c = compute(&mesh, &params).unwrap();
    let t0 = c.texel_frame[0][0];
    for fr in &c.texel_frame {
        assert!((fr[0] - t0).length() < 1e-6, "{} vs {t0}", fr[0]);
        assert!(fr[0].dot(fr[2]).abs() < 1e-12);
    }
    let dir = tempfile::tempdir().unwrap();
    let key = stage::key("test", &params);
    let path = file::write(&dir.path().join("t.stp"), &key, "test", &params, &c).unwrap();
    let png = dir.path().join("png");
    let j = precompute::inspect(&path, &InspectOptions { png: Some(png.clone()), ..Default::default() }).unwrap();
    assert_eq!(j["tangents"], "smooth");
    let tf = &j["tangent_field"];
    for r in tf["roughness_deg"].as_array().unwrap() {
        assert!(r.as_f64().unwrap() < 1e-3, "{tf}");
    }
    assert_eq!(tf["singularities"]["count"], 0);
    assert!(png.join("tangent.png").exists());
}

#[test]
fn direction_rule_on_a_capsule_follows_y_except_at_the_caps_centres() {
    let m = capsule(32, 12, 0.5, 1.0);
    let rule = TangentRule::parse("direction:0,2,0").unwrap();
    assert_eq!(rule, TangentRule::Direction([0.0, 1.0, 0.0]));
    assert_eq!(rule.spec(), "direction:0,1,0");
    let fr = face_frames(&m, rule);
    let mut side = 0;
    for (f, [t, b, n]) in fr.iter().enumerate() {
        assert!((t.length() - 1.0).abs() < 1e-9 && t.dot(*n).abs() < 1e-9 && (b - n.cross(*t)).length() < 1e-9, "face {f}");
        let p = DVec3::Y - *n * n.y;
        let c = m.corners(f);
        let y = (c[0].y + c[1].y + c[2].y) / 3.0;
        if y.abs() < 1.0 {
            side += 1;
            assert!((*t - DVec3::Y).length() < 1e-9, "cylinder face {f}: {t}");
        } else if p.length() >= frames::DIRECTION_FALLBACK_SIN {
            assert!((*t - p.normalize()).length() < 1e-9, "cap face {f}: {t}");
        }
    }
    assert!(side > 0);
    // The rule is continuous in the normal except at the isolated points topology forces:
    // along 360 meridians of the sphere of normals, in 0.1° steps, T turns by more than 11°
    // only where the unnormalized blend p + w·q is nearly zero, and that happens on a tiny
    // share of the sphere (two small discs, one near each of N = ±d).
    let d = DVec3::Y;
    let a = frames::direction_fallback_axis(d);
    let raw = |n: DVec3| {
        let (p, q) = (d - n * d.dot(n), a - n * a.dot(n));
        let s = p.length();
        p + q * if s < frames::DIRECTION_FALLBACK_SIN { (1.0 - s / frames::DIRECTION_FALLBACK_SIN).powi(2) } else { 0.0 }
    };
    for i in 0..360 {
        let phi = (i as f64 + 0.5).to_radians();
        let n_at = |th: f64| DVec3::new(th.sin() * phi.cos(), th.cos(), th.sin() * phi.sin());
        let mut prev = frames::direction_tangent(n_at(0.0), d, a);
        for j in 1..=1800 {
            let n = n_at((j as f64 * 0.1).to_radians());
            let t = frames::direction_tangent(n, d, a);
            assert!(t.dot(prev) >= 0.98 || raw(n).length() < 0.05, "jump at meridian {i}, step {j}: {prev} -> {t}");
            prev = t;
        }
    }
    let k = 200_000;
    let near_zero = (0..k)
        .filter(|&i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / k as f64;
            let r = (1.0 - z * z).sqrt();
            let th = i as f64 * PI * (3.0 - 5f64.sqrt());
            raw(DVec3::new(r * th.cos(), z, r * th.sin())).length() < 0.05
        })
        .count();
    assert!(near_zero * 1000 < k, "{near_zero} of {k} normals near a zero");
    assert!(TangentRule::parse("direction:0,0,0").is_none());
    assert!(TangentRule::parse("direction:1,2").is_none());
    assert_ne!(stage::key("u", &Params { width: 8, height: 8, levels: 1, tangents: rule }), stage::key("u", &Params { width: 8, height: 8, levels: 1, tangents: TangentRule::Direction([1.0, 0.0, 0.0]) }));
}

/// In-plane change of the field between a clean and a noisy copy of a mesh (same faces): the
/// mean |angle| (radians) between T_clean and T_noisy transported into the clean face's plane,
/// after removing the best global rotation (the smooth field is defined up to one).
fn change(clean: &[[DVec3; 3]], noisy: &[[DVec3; 3]]) -> f64 {
    let d: Vec<f64> = clean
        .iter()
        .zip(noisy)
        .map(|(c, n)| {
            let (t, nc) = (c[0], c[2]);
            let tn = n[0] - nc * n[0].dot(nc);
            nc.dot(tn.cross(t)).atan2(tn.dot(t))
        })
        .collect();
    let phase = d.iter().map(|a| a.sin()).sum::<f64>().atan2(d.iter().map(|a| a.cos()).sum::<f64>());
    d.iter().map(|a| { let r = (a - phase).rem_euclid(TAU); r.min(TAU - r) }).sum::<f64>() / d.len() as f64
}

/// Documented bound: on an ellipsoid with radial vertex noise of 20% of the mean edge length,
/// the smooth field changes (mean in-plane angle) at most 0.4× as much as the paper's field.
pub const NOISE_RATIO_BOUND: f64 = 0.4;

#[test]
fn vertex_noise_changes_the_smooth_field_far_less_than_the_paper_field() {
    let mut clean = icosphere(3);
    for p in &mut clean.positions {
        *p *= DVec3::new(1.0, 0.75, 0.55);
    }
    let edge = {
        let t = clean.triangles[0];
        (clean.positions[t[0] as usize] - clean.positions[t[1] as usize]).length()
    };
    let mut noisy = clean.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    for p in &mut noisy.positions {
        let r: f64 = rng.random_range(-1.0..1.0);
        *p += p.normalize() * r * 0.2 * edge;
    }
    let paper = change(&face_frames(&clean, TangentRule::Paper), &face_frames(&noisy, TangentRule::Paper));
    let smooth = change(&face_frames(&clean, SMOOTH), &face_frames(&noisy, SMOOTH));
    eprintln!("noise: paper field changes {:.2}°, smooth {:.2}°", paper.to_degrees(), smooth.to_degrees());
    assert!(smooth < NOISE_RATIO_BOUND * paper, "smooth {smooth} vs paper {paper}");
}

#[test]
fn curvature_weight_aligns_the_field_with_a_cylinder_axis() {
    // On an open cylinder the smoothest fields are all constant-angle; the curvature term picks
    // the least-curvature direction, the axis (z for shapes::prism).
    let m = shapes::prism(24, 8, 0.5, 1.0);
    let rule = TangentRule::parse("smooth:curvature=5").unwrap();
    assert_eq!(rule.spec(), "smooth:curvature=5");
    let fr = face_frames(&m, rule);
    let along = fr.iter().map(|f| f[0].z.abs()).sum::<f64>() / fr.len() as f64;
    assert!(along > 0.99, "mean |T·axis| {along}");
}

#[test]
fn sphere_tables_report_two_singular_points_and_smooth_is_smoother() {
    let mesh = icosphere(3);
    let u = surftex::unwrap::unwrap_mesh(&mesh, &surftex::unwrap::UnwrapOptions { resolution: 128, padding: 2, keep_uvs: false }).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut rough = Vec::new();
    for rule in [TangentRule::Paper, SMOOTH] {
        let params = Params { width: 128, height: 128, levels: 2, tangents: rule };
        let c = compute(&u.mesh, &params).unwrap();
        let path = file::write(&dir.path().join(format!("{}.stp", rule.name())), &stage::key("s", &params), "s", &params, &c).unwrap();
        let j = precompute::inspect(&path, &InspectOptions::default()).unwrap();
        let s = &j["tangent_field"]["singularities"];
        eprintln!("{}: {}", rule.name(), j["tangent_field"]);
        assert_eq!(s["index_sum"], 2, "{}: {s}", rule.name());
        rough.push(j["tangent_field"]["roughness_deg"][0].as_f64().unwrap());
        if rule == SMOOTH {
            assert_eq!(s["count"], 2, "{s}");
        }
    }
    assert!(rough[1] < rough[0], "{rough:?}");
}
