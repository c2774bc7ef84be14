//! Read a tables file and walk one texel's neighbourhood through every level: its level-0 taps
//! (bilinear corners and weights), the taps of other texels that read it (the backward table),
//! and its pooling group and that group's taps at each deeper level.
//!
//! ```sh
//! cargo run --release --example tables_neighbourhood -- suzanne.stp 64 64
//! ```
//!
//! Arguments: TABLES.stp X Y (a pixel of the texture, y counting rows from the top). When the
//! pixel is not a used texel, the used texel nearest to it is shown.

use std::path::PathBuf;
use surftex::precompute::Precompute;
use surftex::tables::{CENTRE, TAPS};
use surftex::Error;

/// (dy, dx) of tap k: taps are row-major over {-1,0,1}², tap 4 the centre.
fn offset(k: usize) -> (i32, i32) {
    (k as i32 / 3 - 1, k as i32 % 3 - 1)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    surftex::cli::run("tables_neighbourhood", move || {
        let [path, x, y] = args.as_slice() else {
            return Err(Error::input("tables_neighbourhood", "usage: TABLES.stp X Y"));
        };
        let coord = |s: &str| s.parse::<i64>().map_err(|_| Error::input(s, "not a pixel coordinate"));
        let (x, y) = (coord(x)?, coord(y)?);
        let file = Precompute::open(&PathBuf::from(path))?; // maps the file and checks everything
        let tables = file.tables();
        let pixel = |t: u32| tables.texel_pixel[t as usize];

        // The used texel at (or nearest to) the pixel; texels are numbered in row-major order.
        let texel = (0..tables.texel_pixel.len() as u32)
            .min_by_key(|&t| {
                let [px, py] = pixel(t);
                (px as i64 - x).pow(2) + (py as i64 - y).pow(2)
            })
            .ok_or_else(|| Error::input(path, "has no used texels"))?;
        let frame = &file.get::<f32>("texel_frame")?[texel as usize * 9..][..9];
        println!("texel {texel} at pixel {:?}; frame rows T {:?} B {:?} N {:?}", pixel(texel), &frame[0..3], &frame[3..6], &frame[6..9]);

        // Level 0: per tap, up to 4 bilinear corners (texel, weight); weight-0 corners are unused.
        let l0 = &tables.levels[0];
        for k in 0..TAPS {
            let slots = (texel as usize * TAPS + k) * l0.corners..(texel as usize * TAPS + k + 1) * l0.corners;
            let weights = l0.tap_weight.expect("level 0 is bilinear");
            let corners: Vec<String> = slots
                .filter(|&s| weights[s] > 0.0)
                .map(|s| format!("{:?}×{:.4}", pixel(l0.tap_index[s]), weights[s]))
                .collect();
            let what = if k == CENTRE { " (centre)" } else { "" };
            println!("  level 0 tap {k} (dy, dx) = {:?}{what}: {}", offset(k), corners.join(" + "));
        }

        // The backward table: which (texel, tap, corner) slots read this texel.
        let back = &l0.back_slots[l0.back_offsets[texel as usize] as usize..l0.back_offsets[texel as usize + 1] as usize];
        let readers: Vec<String> = back
            .iter()
            .map(|&s| {
                let (target, tap) = (s as usize / (TAPS * l0.corners), s as usize / l0.corners % TAPS);
                format!("{:?}:{tap}", pixel(target as u32))
            })
            .collect();
        println!("  read by {} slots (pixel:tap): {}", back.len(), readers.join(" "));

        // Deeper levels: follow the pooling groups; each group's taps are other groups (nearest).
        let mut item = texel;
        for (l, pooling) in tables.poolings.iter().enumerate() {
            let level = &tables.levels[l + 1];
            item = pooling.group_of[item as usize];
            let members = pooling.offsets[item as usize + 1] - pooling.offsets[item as usize];
            let representative = file.get::<u32>(&format!("level{}_representative", l + 1))?[item as usize];
            let taps = &level.tap_index[item as usize * TAPS..][..TAPS];
            println!(
                "  level {} group {item}: {members} level-{l} items, represented by texel {:?}; taps {:?}",
                l + 1,
                pixel(representative),
                taps
            );
        }
        Ok(serde_json::json!({ "texel": texel, "pixel": pixel(texel), "levels": tables.levels.len() }))
    })
}
