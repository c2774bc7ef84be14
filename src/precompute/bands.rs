//! Row bands: the unit of parallel work of the passes that find, for every pixel of a W×H
//! image, its nearest triangle in pixel space ([`super::texels::rasterize`]'s used texels and
//! [`super::gutter`]'s gutter pixels). Faces are binned by the bands of rows their pixel bounds
//! touch (in face order, so each band sees its faces ascending), each band keeps one
//! [`Nearest`] slot per pixel, and the bands' results are concatenated in band order: row-major
//! pixel order whatever the thread count.

/// Rows of pixels per band.
pub const BAND: u32 = 16;

/// Faces by band: `rows[f]` is face f's inclusive pixel-row range (`None`: not rasterized).
pub fn bin(h: u32, rows: impl Iterator<Item = Option<(u32, u32)>>) -> Vec<Vec<u32>> {
    let mut band_faces: Vec<Vec<u32>> = vec![Vec::new(); h.div_ceil(BAND) as usize];
    for (f, r) in rows.enumerate() {
        if let Some((y0, y1)) = r {
            for b in (y0 / BAND)..=(y1 / BAND) {
                band_faces[b as usize].push(f as u32);
            }
        }
    }
    band_faces
}

/// Rows `r0..r1` of band `b`.
pub fn rows(b: usize, h: u32) -> (u32, u32) {
    (b as u32 * BAND, ((b as u32 + 1) * BAND).min(h))
}

/// Per pixel of one band, the nearest face offered so far: (squared pixel distance, face,
/// barycentrics of its closest point); a strictly nearer offer replaces it, so on ties the
/// face offered first (the lowest, faces being offered ascending) is kept.
pub struct Nearest {
    pub r0: u32,
    pub w: usize,
    pub slots: Vec<(f64, u32, [f64; 3])>,
}

impl Nearest {
    pub fn new(r0: u32, r1: u32, w: u32) -> Nearest {
        Nearest { r0, w: w as usize, slots: vec![(f64::INFINITY, u32::MAX, [0.0; 3]); (r1 - r0) as usize * w as usize] }
    }

    pub fn offer(&mut self, x: u32, y: u32, d2: f64, face: u32, bary: [f64; 3]) {
        let slot = &mut self.slots[(y - self.r0) as usize * self.w + x as usize];
        if d2 < slot.0 {
            *slot = (d2, face, bary);
        }
    }

    /// The pixels some face was offered for, row-major: ((x, y), squared distance, face, bary).
    pub fn found(&self) -> impl Iterator<Item = ([u32; 2], f64, u32, [f64; 3])> + '_ {
        self.slots.iter().enumerate().filter(|(_, s)| s.1 != u32::MAX).map(|(i, s)| {
            ([(i % self.w) as u32, self.r0 + (i / self.w) as u32], s.0, s.1, s.2)
        })
    }
}
