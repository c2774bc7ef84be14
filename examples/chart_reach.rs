//! How large a tables file's charts are against a dot: for each directory kept by
//! `make bench-seams DOTS_KEEP=DIR` (DIR/<mesh>-seed<N>/tables.stp; only the tables are read),
//! the charts' sizes in texels and the share of the texels a dot centred on them would meet a
//! seam at, for dot radii R (texel sizes s, default 5 and 10: the generated exemplar's radius at
//! style scale 1 and 2). docs/measures.md (stop 25) uses it to tell the resolution's part in
//! the dot figure (the share of dots a seam crosses, which the bench prints) from the rest.
//!
//! Distance to the seam: a shortest path in the level-0 texel graph (edges of the straight-line
//! length between the texels' surface points) from the nearest continued border texel, the texels
//! that line every seam from the outside (`synth::ties::continued`); for a texel next to the
//! seam that is about half a texel more than its distance to the seam itself. A dot of radius R
//! centred on a texel at distance d < R meets the seam: the share printed is of the texels that
//! are no continued border texels, each weighing one (format 4's UV map is close to conformal,
//! so a texel is about s² of surface everywhere).
//!
//! `cargo run --release --example chart_reach -- [--radii 5,10] DIR/spot-seed0 …`
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use surftex::precompute::Precompute;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut radii = vec![5.0, 10.0];
    if let Some(i) = args.iter().position(|a| a == "--radii") {
        let parsed: Option<Vec<f64>> = args.get(i + 1).and_then(|v| v.split(',').map(|r| r.trim().parse::<f64>().ok().filter(|r| r.is_finite() && *r > 0.0)).collect());
        match parsed {
            Some(r) if !r.is_empty() => radii = r,
            _ => {
                eprintln!("chart_reach: --radii: comma-separated positive radii in texel sizes (e.g. 5,10)");
                std::process::exit(2);
            }
        }
        args.drain(i..i + 2);
    }
    if args.is_empty() {
        eprintln!("usage: chart_reach [--radii 5,10] DIR... (directories kept by make bench-seams DOTS_KEEP=DIR)");
        std::process::exit(2);
    }
    for dir in args {
        match row(std::path::Path::new(&dir), &radii) {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("chart_reach: {dir}: {e}");
                std::process::exit(2);
            }
        }
    }
}

/// A path length in the heap (non-negative and finite, so `total_cmp` orders them), smallest
/// first.
#[derive(PartialEq)]
struct Near(f64, usize);
impl Eq for Near {}
impl Ord for Near {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}
impl PartialOrd for Near {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// One kept directory's line.
fn row(d: &std::path::Path, radii: &[f64]) -> Result<String, Box<dyn std::error::Error>> {
    let pre = Precompute::open(&d.join("tables.stp"))?;
    let pos = pre.get::<f64>("texel_position")?;
    let (off, nb) = (pre.get::<u32>("level0_graph_offsets")?, pre.get::<u32>("level0_graph_neighbours")?);
    let s = pre.get::<f64>("texel_size")?.first().copied().ok_or("no texel_size")?;
    let face = pre.get::<u32>("texel_triangle")?;
    let face_chart = pre.get::<u32>("mesh_face_chart")?;
    let cont = surftex::synth::ties::continued(&pre)?;
    let n = cont.len();
    if pos.len() != 3 * n || off.len() != n + 1 || face.len() != n || nb.iter().any(|&j| j as usize >= n) || face.iter().any(|&f| f as usize >= face_chart.len()) {
        return Err("texel sections are inconsistent".into());
    }
    let p = |i: usize| glam::DVec3::new(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    // Texels per chart (own texels only: a continued one stands for the chart across the seam).
    let charts = face_chart.iter().max().map_or(0, |&m| m as usize + 1);
    let mut per_chart = vec![0usize; charts];
    for i in (0..n).filter(|&i| !cont[i]) {
        per_chart[face_chart[face[i] as usize] as usize] += 1;
    }
    let own: usize = per_chart.iter().sum();
    // The chart a texel picked at random lies in: the texel-weighted median chart size.
    let mut sizes: Vec<usize> = per_chart.iter().copied().filter(|&c| c > 0).collect();
    sizes.sort_unstable();
    let weighted_median = {
        let (mut acc, mut m) = (0usize, 0usize);
        for &c in &sizes {
            acc += c;
            if 2 * acc >= own {
                m = c;
                break;
            }
        }
        m
    };
    // Multi-source shortest paths from the continued border texels.
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    for i in (0..n).filter(|&i| cont[i]) {
        dist[i] = 0.0;
        heap.push(Near(0.0, i));
    }
    while let Some(Near(dv, v)) = heap.pop() {
        if dv > dist[v] {
            continue;
        }
        for &j in &nb[off[v] as usize..off[v + 1] as usize] {
            let j = j as usize;
            let nd = dv + p(v).distance(p(j)) / s;
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(Near(nd, j));
            }
        }
    }
    let within: Vec<String> = radii
        .iter()
        .map(|&r| format!("R {r}: {:.1} %", (0..n).filter(|&i| !cont[i] && dist[i] < r).count() as f64 / own.max(1) as f64 * 100.0))
        .collect();
    let mut own_d: Vec<f64> = (0..n).filter(|&i| !cont[i]).map(|i| dist[i]).filter(|d| d.is_finite()).collect();
    own_d.sort_by(f64::total_cmp);
    Ok(format!(
        "{}: {} texels ({} continued), {} charts with texels, texel-weighted median chart {} texels (largest {}), median distance to a seam {:.1} s; a dot centred on a texel meets a seam: {}",
        d.display(),
        own,
        n - own,
        sizes.len(),
        weighted_median,
        sizes.last().copied().unwrap_or(0),
        own_d.get(own_d.len() / 2).copied().unwrap_or(f64::NAN),
        within.join(", ")
    ))
}
