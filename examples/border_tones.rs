//! A dot texture near chart borders against inside a chart: for each directory kept by
//! `make bench-seams DOTS_KEEP=DIR` (DIR/<mesh>-seed<N>: texture.png, tables.stp; mesh.glb
//! for a synthesized one), the texels that are not continued border texels, by their graph
//! distance (hops in the level-0 texel graph) from the nearest continued border texel (which
//! line every seam): the share in the dot class, the share of *mid-tone* texels (the dot
//! measure's coverage between 0.25 and 0.75: neither ground nor dot, a soft edge or a dot
//! half formed), and the mean RGB step to their graph neighbours. Painted dots
//! (`SEAMS_PARTS=painted DOTS_KEEP=DIR`) are the control: their mid-tone share is the same at
//! every distance. docs/measures.md (stop 14).
//!
//! `cargo run --release --example border_tones -- DIR/spot-seed0 DIR/spot-seed1 …`
use surftex::measure::dots;
use surftex::precompute::Precompute;
fn main() {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    if dirs.is_empty() {
        eprintln!("usage: border_tones DIR... (directories kept by make bench-seams DOTS_KEEP=DIR)");
        std::process::exit(2);
    }
    for dir in dirs {
        match row(std::path::Path::new(&dir)) {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("border_tones: {dir}: {e}");
                std::process::exit(2);
            }
        }
    }
}

/// One kept directory's line.
fn row(d: &std::path::Path) -> Result<String, Box<dyn std::error::Error>> {
    let pre = Precompute::open(&d.join("tables.stp"))?;
    let img = if d.join("mesh.glb").is_file() {
        surftex::measure::load_textured(d)?.1
    } else {
        surftex::synth::image_io::load_style(&d.join("texture.png"), 1.0)?
    };
    let t = pre.tables();
    if (img.width, img.height) != (t.width as usize, t.height as usize) {
        return Err(format!("texture {}x{}, tables {}x{}", img.width, img.height, t.width, t.height).into());
    }
    let cont = surftex::synth::ties::continued(&pre)?;
    let (off, nb) = (pre.get::<u32>("level0_graph_offsets")?, pre.get::<u32>("level0_graph_neighbours")?);
    let colours = dots::texel_colours(t.texel_pixel, &img).ok_or("a texel lies outside the texture")?;
    let seg = dots::segment(off, nb, &colours);
    let n = cont.len();
    // Graph hops from the nearest continued border texel, up to 6.
    let mut hop = vec![u32::MAX; n];
    let mut q = std::collections::VecDeque::new();
    for i in 0..n {
        if cont[i] {
            hop[i] = 0;
            q.push_back(i);
        }
    }
    while let Some(i) = q.pop_front() {
        if hop[i] >= 6 {
            continue;
        }
        for &j in &nb[off[i] as usize..off[i + 1] as usize] {
            let j = j as usize;
            if hop[j] == u32::MAX {
                hop[j] = hop[i] + 1;
                q.push_back(j);
            }
        }
    }
    let mut rows = String::new();
    for (lab, lo, hi) in [("hop1", 1, 1), ("hop2", 2, 2), ("hop3-4", 3, 4), ("inside(>=5)", 5, u32::MAX)] {
        let sel: Vec<usize> = (0..n).filter(|&i| !cont[i] && hop[i] >= lo && hop[i] <= hi).collect();
        let k = sel.len() as f64;
        let mid = sel.iter().filter(|&&i| seg.coverage[i] > 0.25 && seg.coverage[i] < 0.75).count() as f64 / k;
        let dot = sel.iter().filter(|&&i| seg.dot_class[i]).count() as f64 / k;
        // Mean colour step to graph neighbours that are not continued texels.
        let (mut st, mut m) = (0.0, 0);
        for &i in &sel {
            for &j in &nb[off[i] as usize..off[i + 1] as usize] {
                let j = j as usize;
                if !cont[j] {
                    st += (0..3).map(|c| (colours[3 * i + c] - colours[3 * j + c]).powi(2)).sum::<f32>().sqrt() as f64;
                    m += 1;
                }
            }
        }
        rows += &format!(" | {lab}: {} texels, dot {:.3}, mid-tone {:.3}, step {:.4}", sel.len(), dot, mid, st / m as f64);
    }
    Ok(format!("{}{rows}", d.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default()))
}
