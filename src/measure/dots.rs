//! The dot measure: synthesize with an exemplar of round dots, then measure the dots *on the
//! surface*, through the texel positions and the level-0 texel graph (which joins texels across
//! UV seams, so a dot cut by a seam is one dot).
//!
//! 1. The ground colour is the per-channel median of the texels' colours (the ground covers
//!    most of a dot texture); each texel's RGB distance from it is thresholded by Otsu's rule
//!    over a 256-bin histogram; the dots are the texels far from the ground.
//! 2. Dots are the connected components of dot texels in the texel graph, their holes filled
//!    (a ground component touching one dot alone and smaller than it: a light centre), with at
//!    least [`MIN_TEXELS`] texels that are not continued border texels (smaller specks are
//!    noise, not dots); a dot with a texel at the mesh boundary ([`near_boundary`]) is left
//!    out (the boundary cuts it).
//! 3. Per dot, the weighted covariance of its texels flattened onto its tangent plane
//!    ([`flattened_covariance`]), each texel standing for its *piece of the surface*
//!    ([`texel_pieces`]: its pixel square clipped to the UV triangles, at the piece's
//!    centroid, weighing its area; the pieces tile the surface, so along a seam neither side
//!    is missing nor counted twice, and a continued border texel enters at its own piece, not
//!    at its continued point, which the chart across the seam also covers), and on the dot's
//!    edge weighing its coverage too (the edge antialiased, [`shapes_inside`]). Painted round
//!    dots measure as round crossed by a seam as inside a chart where the surface bends alike
//!    ([`painted`], [`Dot::bend`]; docs/measures.md). With eigenvalues λ1 ≥ λ2 the *aspect ratio* is
//!    √(λ1/λ2) (1 for a round dot) and the *radius* 2·(λ1·λ2)^¼ (exact for a uniform disc,
//!    whose variance is r²/4 along every axis), in texel sizes s.
//! 4. The figures: median aspect ratio, and the spread of the radii as their coefficient of
//!    variation (standard deviation / mean); several textures' dots can be pooled
//!    ([`Shapes::pool`]) and two samples' medians compared ([`median_difference_ci`]). A
//!    surface chain that stretches or shrinks the texture shows up as aspect ratios above the
//!    flat grid's and a wider radius spread.

use glam::DVec3;
use crate::precompute::texels::{pixel_jacobian, pixel_stretch};

/// Smallest component counted as a dot.
pub const MIN_TEXELS: usize = 6;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DotMeasure {
    pub dots: usize,
    pub median_aspect: f64,
    /// A distribution-free 95 % confidence interval of the median aspect (the order statistics
    /// at ranks n/2 ∓ 0.98·√n): with a few dozen dots it is wide, and a difference between two
    /// meshes inside it is not shown by the figure.
    pub aspect_ci: [f64; 2],
    /// Mean radius in texel sizes.
    pub mean_radius: f64,
    /// Standard deviation of the radii / their mean.
    pub radius_cv: f64,
    /// The threshold on the RGB distance from the ground colour, and whether the dots are on
    /// average darker than the ground (Rec. 709 luminance).
    pub threshold: f64,
    pub dark_dots: bool,
}

impl DotMeasure {
    pub fn json(&self) -> serde_json::Value {
        let num = |v: f64| if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null };
        serde_json::json!({
            "dots": self.dots,
            "median_aspect": num(self.median_aspect),
            "median_aspect_ci95": [num(self.aspect_ci[0]), num(self.aspect_ci[1])],
            "mean_radius_texels": num(self.mean_radius),
            "radius_cv": num(self.radius_cv),
            "threshold": self.threshold,
            "dark_dots": self.dark_dots,
        })
    }
}

/// Otsu's threshold of values in [0, 1] (256 bins): the bin edge maximizing the between-class
/// variance.
pub fn otsu(values: &[f64]) -> f64 {
    let mut hist = [0u64; 256];
    for &v in values {
        hist[((v.clamp(0.0, 1.0) * 255.0).round()) as usize] += 1;
    }
    let total = values.len() as f64;
    let sum: f64 = hist.iter().enumerate().map(|(i, &c)| i as f64 * c as f64).sum();
    let (mut w0, mut s0, mut best, mut at) = (0.0, 0.0, -1.0, 0usize);
    for (i, &c) in hist.iter().enumerate() {
        w0 += c as f64;
        s0 += i as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (s0 / w0, (sum - s0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            at = i;
        }
    }
    (at as f64 + 0.5) / 255.0
}

/// The distribution-free 95 % confidence interval of the median of sorted values: the order
/// statistics at 1-based ranks n/2 − 0.98√n and n/2 + 1 + 0.98√n, rounded (the normal
/// approximation of the binomial(n, ½) count below the median; n = 15 gives ranks 4 and 12), NaN where n is too small for either.
fn median_interval(sorted: &[f64]) -> [f64; 2] {
    let n = sorted.len() as f64;
    let half = 0.98 * n.sqrt();
    let (lo, hi) = ((n / 2.0 - half).round(), (n / 2.0 + 1.0 + half).round());
    let at = |rank: f64| if rank >= 1.0 && rank <= n { sorted[rank as usize - 1] } else { f64::NAN };
    [at(lo), at(hi)]
}

/// Covariance of a weighted point set (point, weight).
fn covariance(p: impl Iterator<Item = (DVec3, f64)> + Clone) -> [[f64; 3]; 3] {
    let k: f64 = p.clone().map(|(_, w)| w).sum();
    let mean: DVec3 = p.clone().map(|(q, w)| q * w).sum::<DVec3>() / k;
    let mut c = [[0.0; 3]; 3];
    for (q, w) in p {
        let d = (q - mean).to_array();
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] += w * d[i] * d[j] / k;
            }
        }
    }
    c
}

/// Unit eigenvector of a symmetric 3×3 matrix for eigenvalue `l` (the longest cross product
/// of two rows of A − l·I); `None` if the eigenvalue is not simple.
fn eigenvector(a: [[f64; 3]; 3], l: f64) -> Option<DVec3> {
    let r = |i: usize| DVec3::new(a[i][0], a[i][1], a[i][2]) - DVec3::from_array([0, 1, 2].map(|j| if i == j { l } else { 0.0 }));
    let best = [r(0).cross(r(1)), r(0).cross(r(2)), r(1).cross(r(2))].into_iter().max_by(|x, y| x.length_squared().total_cmp(&y.length_squared()))?;
    (best.length_squared() > 0.0).then(|| best.normalize())
}

/// Eigenvalues (descending) of a dot's texels after flattening onto its tangent plane: the
/// plane's normal is the 3D covariance's least axis, and each texel is laid in the plane at
/// its chord distance from the dot's centre (the texel nearest the mean) in the direction of
/// its tangential offset (an azimuthal equidistant map). A 3D covariance alone shrinks a dot
/// across a curved direction (a cap's points project at R·sin φ, not R·φ): round dots of
/// radius 3.5 s painted on spot's texels at 128² measured aspect 1.10 that way.
///
/// Each texel weighs `weight`: its surface area (where the UV map is denser in one part of a
/// dot than in another, the texels' count would pull the moments towards the dense part) times
/// its coverage on the dot's edge ([`shapes_inside`]).
fn flattened_covariance(positions: &[DVec3], members: &[usize], weight: &[f64]) -> Option<Flattened> {
    let c3 = covariance(members.iter().zip(weight).map(|(&t, &w)| (positions[t], w)));
    let e3 = eigen3(c3);
    let n = eigenvector(c3, e3[2])?;
    let k: f64 = weight.iter().sum();
    let mean: DVec3 = members.iter().zip(weight).map(|(&t, &w)| positions[t] * w).sum::<DVec3>() / k;
    let centre_texel = *members.iter().min_by(|&&a, &&b| positions[a].distance_squared(mean).total_cmp(&positions[b].distance_squared(mean)))?;
    let centre = positions[centre_texel];
    let flat = members.iter().zip(weight).map(|(&t, &w)| {
        let d = positions[t] - centre;
        let tan = d - n * n.dot(d);
        let l = tan.length();
        (if l > 0.0 { tan * (d.length() / l) } else { DVec3::ZERO }, w)
    });
    let c = covariance(flat);
    let eigenvalues = eigen3(c);
    // A round dot's λ1 = λ2 has no axis: zero, and [`orientations`] leaves it out.
    let axis = if eigenvalues[0] > eigenvalues[1] { eigenvector(c, eigenvalues[0]).unwrap_or(DVec3::ZERO) } else { DVec3::ZERO };
    Some(Flattened { eigenvalues, axis, centre: centre_texel })
}

/// What [`flattened_covariance`] finds of one dot.
struct Flattened {
    /// λ1 ≥ λ2 ≥ λ3 (λ3 ≈ 0: the flattened points lie in a plane).
    eigenvalues: [f64; 3],
    /// The major axis (λ1's eigenvector, unit, world), zero where λ1 = λ2.
    axis: DVec3,
    /// The texel nearest the weighted mean.
    centre: usize,
}

/// Radius (texel sizes) of the patch around a dot's centre whose bend [`Dot::bend`] is: the
/// generated exemplar's dot radius, fixed, so the bend does not grow with a dot's own length.
pub const BEND_RADIUS: f64 = 5.0;

/// [`Dot::bend`] of the surface around `centre`: the texels' points within `BEND_RADIUS`·s,
/// each weighing `area`.
fn bend_at(positions: &[DVec3], area: &[f64], centre: DVec3, s: f64) -> f64 {
    let r2 = (BEND_RADIUS * s).powi(2);
    let near: Vec<(DVec3, f64)> = positions.iter().zip(area).filter(|(p, _)| p.distance_squared(centre) <= r2).map(|(&p, &a)| (p, a)).collect();
    if near.len() < 3 {
        return f64::NAN;
    }
    let e = eigen3(covariance(near.iter().copied()));
    (e[2].max(0.0) / (e[0] * e[1]).max(0.0).sqrt()).sqrt()
}

/// Eigenvalues of a symmetric 3×3 matrix, descending (the closed trigonometric form; one 3×3
/// per dot does not earn a linear-algebra dependency).
fn eigen3(a: [[f64; 3]; 3]) -> [f64; 3] {
    let p1 = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
    let mut e = if p1 == 0.0 {
        [a[0][0], a[1][1], a[2][2]]
    } else {
        let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
        let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * p1;
        let p = (p2 / 6.0).sqrt();
        let b = |i: usize, j: usize| (a[i][j] - if i == j { q } else { 0.0 }) / p;
        let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1)) - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
            + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
        let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
        let e1 = q + 2.0 * p * phi.cos();
        let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
        [e1, 3.0 * q - e1 - e3, e3]
    };
    e.sort_by(|x, y| y.total_cmp(x));
    e
}

/// The dot measure of per-texel colours (`texels × 3`, in [0, 1]) on texels at `positions`,
/// adjacent by the CSR graph (`offsets`, `neighbours`), with texel size `s`.
pub fn measure(positions: &[DVec3], offsets: &[u32], neighbours: &[u32], colours: &[f32], s: f64) -> DotMeasure {
    measure_counting(positions, offsets, neighbours, colours, s, &vec![true; positions.len()])
}

/// The dot texels of per-texel colours and their connected components: what the measure
/// sees before it measures anything (also drawn by [`mask`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Segmentation {
    /// Otsu's threshold on the RGB distance from the ground colour, and whether the dot class
    /// is on average darker than the ground.
    pub threshold: f64,
    pub dark_dots: bool,
    /// Per texel: in the dot class by the threshold.
    pub dot_class: Vec<bool>,
    /// Every dot (specks included): a connected component of dot-class texels in the texel
    /// graph with its holes filled (the texels of every ground component that touches this
    /// dot alone and is smaller than it).
    pub components: Vec<Vec<usize>>,
    /// Per texel: how far its colour is from the ground's towards the dots', clamped to
    /// [0, 1] (0 at the ground class's median distance from the ground colour, 1 at the dot
    /// class's): the share of the texel a dot covers, where a dot's edge crosses it.
    pub coverage: Vec<f64>,
}

/// Connected components of the texels with `class` set, in the CSR graph; `label[t]` is the
/// component of t (`u32::MAX` outside the class).
fn components(offsets: &[u32], neighbours: &[u32], class: &[bool]) -> (Vec<Vec<usize>>, Vec<u32>) {
    let n = class.len();
    let mut label = vec![u32::MAX; n];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        if label[start] != u32::MAX || !class[start] {
            continue;
        }
        let id = out.len() as u32;
        label[start] = id;
        stack.push(start);
        let mut members = Vec::new();
        while let Some(t) = stack.pop() {
            members.push(t);
            for &j in &neighbours[offsets[t] as usize..offsets[t + 1] as usize] {
                let j = j as usize;
                if label[j] == u32::MAX && class[j] {
                    label[j] = id;
                    stack.push(j);
                }
            }
        }
        out.push(members);
    }
    (out, label)
}

/// Find the ground colour (the per-channel median of `colours`, `texels × 3`), threshold each
/// texel's RGB distance from it by Otsu's rule, find the connected components of the far class
/// in the CSR graph and fill their holes. Distance from the ground rather than luminance,
/// because the exemplar's dots are a dark purple rim around a light orange or green centre:
/// by luminance the centre falls on the ground's side and the dot becomes a ring, and a ring
/// that the synthesis opened on one side measures as an arc. The holes are filled for the
/// centres that come out close to the ground colour all the same.
pub fn segment(offsets: &[u32], neighbours: &[u32], colours: &[f32]) -> Segmentation {
    let n = offsets.len() - 1;
    let median = |c: usize| {
        let mut v: Vec<f32> = (0..n).map(|t| colours[3 * t + c]).collect();
        v.sort_by(f32::total_cmp);
        v.get(n / 2).copied().unwrap_or(0.0) as f64
    };
    let ground = [median(0), median(1), median(2)];
    // Scaled by 1/√3 into [0, 1], the range `otsu` bins.
    let far: Vec<f64> = (0..n)
        .map(|t| ((0..3).map(|c| (colours[3 * t + c] as f64 - ground[c]).powi(2)).sum::<f64>() / 3.0).sqrt())
        .collect();
    let threshold = otsu(&far);
    let dot_class: Vec<bool> = far.iter().map(|&d| d > threshold).collect();
    let lum = |t: usize| 0.2126 * colours[3 * t] as f64 + 0.7152 * colours[3 * t + 1] as f64 + 0.0722 * colours[3 * t + 2] as f64;
    let mean_lum = |dot: bool| {
        let (sum, k) = (0..n).filter(|&t| dot_class[t] == dot).fold((0.0, 0usize), |(s, k), t| (s + lum(t), k + 1));
        sum / k.max(1) as f64
    };
    let dark_dots = mean_lum(true) < mean_lum(false);
    let (mut dots, dot_label) = components(offsets, neighbours, &dot_class);
    let ground_class: Vec<bool> = dot_class.iter().map(|&d| !d).collect();
    let (grounds, _) = components(offsets, neighbours, &ground_class);
    for g in grounds {
        let mut touches = g.iter().flat_map(|&t| &neighbours[offsets[t] as usize..offsets[t + 1] as usize]).map(|&j| dot_label[j as usize]).filter(|&l| l != u32::MAX);
        let Some(first) = touches.next() else { continue };
        if touches.all(|l| l == first) && g.len() < dots[first as usize].len() {
            dots[first as usize].extend(g);
        }
    }
    let class_median = |dot: bool| {
        let mut v: Vec<f64> = (0..n).filter(|&t| dot_class[t] == dot).map(|t| far[t]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let (g0, d0) = (class_median(false), class_median(true));
    let coverage = far.iter().map(|&d| if d0 > g0 { ((d - g0) / (d0 - g0)).clamp(0.0, 1.0) } else { 1.0 }).collect();
    Segmentation { threshold, dark_dots, dot_class, components: dots, coverage }
}

/// One dot's shape: its aspect ratio and radius (in texel sizes), as step 3 defines them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dot {
    pub aspect: f64,
    pub radius: f64,
    /// How many charts its counted texels lie in (> 1: a seam crosses it; 1 where the charts
    /// are not known).
    pub charts: usize,
    /// The direction it is longest in: the flattened shape's major axis (unit, world; zero
    /// for a dot exactly round), to tell what it stretches along ([`orientations`]).
    pub axis: DVec3,
    /// Its centre: the texel nearest the weighted mean of its texels.
    pub centre: usize,
    /// How far the surface bends around it: √(λ3 / √(λ1·λ2)) of the 3D covariance of every
    /// texel's point within [`BEND_RADIUS`] texel sizes of its centre (whatever their colour,
    /// so a long dot does not bend more than a round one in the same place), the spread off
    /// their plane over their radius: 0 on a plane, ≈ 0.29·r/R for a patch of radius r on a
    /// sphere of radius R. Dots a seam crosses sit where the surface bends more (the unwrap
    /// cuts charts there), so a crossed-vs-inside comparison is fair only at equal bend.
    pub bend: f64,
}

/// The dots of one texture (or of several pooled, [`Shapes::pool`]) before they are summed up
/// into a [`DotMeasure`].
#[derive(Clone, Debug, PartialEq)]
pub struct Shapes {
    pub dots: Vec<Dot>,
    /// The segmentation's threshold (the mean over the pooled textures) and whether the dots
    /// are darker than the ground (in the majority of them).
    pub threshold: f64,
    pub dark_dots: bool,
    /// How many textures were pooled (1 for one texture).
    pub textures: usize,
}

impl Shapes {
    /// The dots of several textures as one sample (several seeds of one mesh: the figure needs
    /// more dots than one texture holds).
    pub fn pool(parts: &[Shapes]) -> Shapes {
        let textures: usize = parts.iter().map(|p| p.textures).sum();
        let threshold = parts.iter().map(|p| p.threshold * p.textures as f64).sum::<f64>() / textures as f64;
        let dark = parts.iter().filter(|p| p.dark_dots).map(|p| p.textures).sum::<usize>() * 2 > textures;
        Shapes { dots: parts.iter().flat_map(|p| p.dots.iter().copied()).collect(), threshold, dark_dots: dark, textures }
    }

    /// The sorted aspect ratios.
    pub fn aspects(&self) -> Vec<f64> {
        let mut a: Vec<f64> = self.dots.iter().map(|d| d.aspect).collect();
        a.sort_by(f64::total_cmp);
        a
    }

    pub fn measure(&self) -> DotMeasure {
        let aspects = self.aspects();
        let median_aspect = median(&aspects);
        let aspect_ci = median_interval(&aspects);
        let k = self.dots.len() as f64;
        let mean_radius = self.dots.iter().map(|d| d.radius).sum::<f64>() / k;
        let sd = (self.dots.iter().map(|d| (d.radius - mean_radius).powi(2)).sum::<f64>() / k).sqrt();
        DotMeasure { dots: self.dots.len(), median_aspect, aspect_ci, mean_radius, radius_cv: sd / mean_radius, threshold: self.threshold, dark_dots: self.dark_dots }
    }
}

/// The median of sorted values (the upper one of an even count, as [`Shapes::measure`]).
pub fn median(sorted: &[f64]) -> f64 {
    if sorted.is_empty() { f64::NAN } else { sorted[sorted.len() / 2] }
}

/// A 95 % interval of median(a) − median(b) for two independent samples: the percentile
/// bootstrap (2,000 resamples of each, a fixed-seed ChaCha8 stream, so the same samples give
/// the same interval). The figure's goal is about this difference, and the two medians'
/// own intervals overlapping says little about it.
pub fn median_difference_ci(a: &[f64], b: &[f64]) -> [f64; 2] {
    use rand::{Rng, SeedableRng};
    if a.is_empty() || b.is_empty() {
        return [f64::NAN; 2];
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut resample = |v: &[f64]| {
        let mut r: Vec<f64> = (0..v.len()).map(|_| v[rng.random_range(0..v.len())]).collect();
        r.sort_by(f64::total_cmp);
        median(&r)
    };
    let mut d: Vec<f64> = (0..2000).map(|_| resample(a) - resample(b)).collect();
    d.sort_by(f64::total_cmp);
    [d[49], d[1950]]
}

/// The dots of per-texel colours as [`measure_counting`] finds them, one [`Dot`] each.
pub fn shapes_counting(positions: &[DVec3], offsets: &[u32], neighbours: &[u32], colours: &[f32], s: f64, counted: &[bool]) -> Shapes {
    shapes_inside(positions, offsets, neighbours, colours, s, counted, counted, &vec![false; positions.len()], &vec![1.0; positions.len()], &[])
}

/// [`shapes_counting`], leaving out every dot with a texel at the mesh boundary (`at_boundary`,
/// [`near_boundary`]): the boundary cuts such a dot, and a half disc measures aspect ≈ 1.9
/// whatever the surface does. On the flat grid (a square with a boundary) about one dot in six
/// touches it, enough to move the baseline's median; a closed mesh has none.
///
/// `positions`: where each texel's weight sits in a dot's shape (for a texture on tables, its
/// piece's centroid, [`texel_pieces`]); `counted`: the texels that enter a shape; `own`: those
/// that count towards [`MIN_TEXELS`] and [`Dot::charts`] (not continued border texels).
/// `area`: each texel's surface area (its piece's, [`texel_pieces`], or [`texel_areas`]; the
/// shape's moments weigh it), any unit. `chart`: each texel's chart, for [`Dot::charts`]
/// (empty: unknown).
#[allow(clippy::too_many_arguments)]
pub fn shapes_inside(positions: &[DVec3], offsets: &[u32], neighbours: &[u32], colours: &[f32], s: f64, counted: &[bool], own: &[bool], at_boundary: &[bool], area: &[f64], chart: &[u32]) -> Shapes {
    let seg = segment(offsets, neighbours, colours);
    let mut in_dot = vec![u32::MAX; positions.len()];
    for (k, c) in seg.components.iter().enumerate() {
        for &t in c {
            in_dot[t] = k as u32;
        }
    }
    let nb = |t: usize| neighbours[offsets[t] as usize..offsets[t + 1] as usize].iter().map(|&j| j as usize);
    let mut dots = Vec::new();
    let mut weight = vec![0.0f64; positions.len()];
    for (k, mut members) in seg.components.into_iter().enumerate() {
        if members.iter().any(|&t| at_boundary[t]) {
            continue;
        }
        if members.iter().filter(|&&t| own[t]).count() < MIN_TEXELS {
            continue;
        }
        let mut charts: Vec<u32> = if chart.is_empty() { vec![0] } else { members.iter().filter(|&&t| own[t]).map(|&t| chart[t]).collect() };
        members.retain(|&t| counted[t]);
        charts.sort_unstable();
        charts.dedup();
        // The edge antialiased: a member on the dot's edge (a neighbour outside it) weighs its
        // coverage, and so does the ring of ground texels just outside, which the threshold
        // cut off; inside, every texel weighs 1 (the synthesis varies the dots' colour, and a
        // light centre is the dot all the same). A thresholded edge moves by up to a texel
        // with the dot's position against the texel lattice, which for dots 10 texels across
        // is an aspect noise of several hundredths.
        let mut ring = Vec::new();
        for &t in &members {
            let edge = nb(t).any(|j| in_dot[j] != k as u32);
            weight[t] = if edge { seg.coverage[t].max(0.5) } else { 1.0 };
            for j in nb(t) {
                if in_dot[j] == u32::MAX && counted[j] && weight[j] == 0.0 && seg.coverage[j] > 0.0 {
                    weight[j] = seg.coverage[j].min(0.5);
                    ring.push(j);
                }
            }
        }
        members.extend(ring.iter().copied());
        let w: Vec<f64> = members.iter().map(|&t| weight[t] * area[t]).collect();
        for &t in &members {
            weight[t] = 0.0;
        }
        let Some(Flattened { eigenvalues: e, axis, centre }) = flattened_covariance(positions, &members, &w) else { continue };
        let bend = bend_at(positions, area, positions[centre], s);
        dots.push(Dot { aspect: (e[0] / e[1]).sqrt(), radius: 2.0 * (e[0] * e[1]).sqrt().sqrt() / s, charts: charts.len(), axis, centre, bend });
    }
    Shapes { dots, threshold: seg.threshold, dark_dots: seg.dark_dots, textures: 1 }
}

/// [`measure`] where only the texels with `counted` set enter a dot's shape (all of them join
/// dots): the continued border texels ([`crate::synth::ties::continued`]) stand for points the
/// chart across the seam also covers, and counted twice they weigh a strip along every seam
/// through a dot double, stretching it along the seam (round dots painted on spot's texels at
/// 128²: median aspect 1.10 with them, see docs/measures.md). So `counted` is the *negation*
/// of `continued`.
pub fn measure_counting(positions: &[DVec3], offsets: &[u32], neighbours: &[u32], colours: &[f32], s: f64, counted: &[bool]) -> DotMeasure {
    shapes_counting(positions, offsets, neighbours, colours, s, counted).measure()
}

/// A precompute file's texels with a texture's colours at their pixels: what [`of_texture`]
/// and [`mask`] read.
struct OnTexels {
    positions: Vec<DVec3>,
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
    colours: Vec<f32>,
    s: f64,
    /// Every texel enters a dot's shape ([`texel_pieces`]: continued border texels too, each
    /// at its own piece of the surface).
    counted: Vec<bool>,
    /// Not a continued border texel ([`crate::synth::ties::continued`]): these count towards
    /// [`MIN_TEXELS`] and say which charts a dot lies in.
    own: Vec<bool>,
    /// Within one texel size of the mesh boundary ([`near_boundary`]).
    at_boundary: Vec<bool>,
    /// Surface area per texel: its piece's ([`texel_pieces`]).
    area: Vec<f64>,
    /// Chart per texel (its face's).
    chart: Vec<u32>,
}

/// Per texel: the surface area one pixel covers in its face (the face's 3D area over its UV
/// area in pixels), in world units². A face without UV area gives its texels the median.
/// (The measure of a texture weighs each texel's piece of surface instead, [`texel_pieces`]:
/// a whole pixel's area at a border texel's point counts a strip along each seam up to a
/// texel too much or too little, depending on where the border crosses the pixel row.)
pub fn texel_areas(mesh: &crate::mesh::Mesh, texel_face: &[u32], width: u32, height: u32) -> Vec<f64> {
    let per_face: Vec<f64> = (0..mesh.triangles.len())
        .map(|f| {
            let [a, b, c] = mesh.triangles[f].map(|v| mesh.positions[v as usize]);
            let [p, q, r] = mesh.uv_triangles[f].map(|v| mesh.uvs[v as usize] * glam::DVec2::new(width as f64, height as f64));
            let uv = ((q - p).perp_dot(r - p) / 2.0).abs();
            let world = (b - a).cross(c - a).length() / 2.0;
            if uv > 0.0 && world.is_finite() { world / uv } else { f64::NAN }
        })
        .collect();
    let mut sorted: Vec<f64> = texel_face.iter().map(|&f| per_face[f as usize]).filter(|a| a.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(1.0);
    texel_face.iter().map(|&f| Some(per_face[f as usize]).filter(|a| a.is_finite()).unwrap_or(median)).collect()
}

/// Per texel: whether its surface point lies within one texel size `s` of a boundary edge of
/// the mesh (an edge with one face, or a non-manifold one) that touches its face (a boundary
/// edge at one of the face's corners).
pub fn near_boundary(mesh: &crate::mesh::Mesh, texel_face: &[u32], positions: &[DVec3], s: f64) -> Vec<bool> {
    let links = mesh.topology().links;
    let mut at_vertex: Vec<Vec<[DVec3; 2]>> = vec![Vec::new(); mesh.positions.len()];
    for (f, l) in links.iter().enumerate() {
        for e in 0..3 {
            if l[e].across().is_none() {
                let (a, b) = (mesh.triangles[f][e] as usize, mesh.triangles[f][(e + 1) % 3] as usize);
                let seg = [mesh.positions[a], mesh.positions[b]];
                at_vertex[a].push(seg);
                at_vertex[b].push(seg);
            }
        }
    }
    let distance = |p: DVec3, [a, b]: [DVec3; 2]| {
        let d = b - a;
        let t = if d.length_squared() > 0.0 { ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        p.distance(a + d * t)
    };
    texel_face
        .iter()
        .zip(positions)
        .map(|(&f, &p)| mesh.triangles.get(f as usize).is_some_and(|tri| tri.iter().any(|&v| at_vertex[v as usize].iter().any(|&seg| distance(p, seg) <= s))))
        .collect()
}

/// Each texel's colour (RGB) read at its own pixel of `img` (row 0 at the top, as the tables'
/// `texel_pixel`); `None` when a texel lies outside the image.
pub fn texel_colours(texel_pixel: &[[u32; 2]], img: &crate::synth::image_io::Rgb) -> Option<Vec<f32>> {
    if texel_pixel.iter().any(|p| p[0] as usize >= img.width || p[1] as usize >= img.height) {
        return None;
    }
    Some(
        texel_pixel
            .iter()
            .flat_map(|p| {
                let i = (p[1] as usize * img.width + p[0] as usize) * 3;
                [img.data[i], img.data[i + 1], img.data[i + 2]]
            })
            .collect(),
    )
}

impl OnTexels {
    fn read(pre: &crate::precompute::Precompute, img: &crate::synth::image_io::Rgb) -> crate::error::Result<OnTexels> {
        use crate::error::Error;
        let t = pre.tables();
        if img.width != t.width as usize || img.height != t.height as usize {
            return Err(Error::input(pre.path(), format!("tables are {}x{}, the texture {}x{}", t.width, t.height, img.width, img.height)));
        }
        let positions: Vec<DVec3> = pre.get::<f64>("texel_position")?.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect();
        let (off, nb) = (pre.get::<u32>("level0_graph_offsets")?, pre.get::<u32>("level0_graph_neighbours")?);
        let s = pre.get::<f64>("texel_size")?.first().copied().unwrap_or(1.0);
        let colours = texel_colours(t.texel_pixel, img).ok_or_else(|| Error::input(pre.path(), "a texel lies outside the image"))?;
        if positions.len() != t.texel_pixel.len() || off.len() != positions.len() + 1 || nb.iter().any(|&j| j as usize >= positions.len()) {
            return Err(Error::input(pre.path(), "texel sections are inconsistent"));
        }
        let own: Vec<bool> = crate::synth::ties::continued(pre)?.into_iter().map(|c| !c).collect();
        let face = pre.get::<u32>("texel_triangle")?;
        let mesh = pre.mesh();
        if face.len() != positions.len() || face.iter().any(|&f| f as usize >= mesh.triangles.len()) || mesh.triangles.iter().flatten().any(|&v| v as usize >= mesh.positions.len()) {
            return Err(Error::input(pre.path(), "texel faces or the mesh are inconsistent"));
        }
        if mesh.uv_triangles.len() != mesh.triangles.len() || mesh.uv_triangles.iter().flatten().any(|&v| v as usize >= mesh.uvs.len()) {
            return Err(Error::input(pre.path(), "the mesh's UV triangles are inconsistent"));
        }
        let at_boundary = near_boundary(&mesh, face, &positions, s);
        let mut at_pixel = vec![u32::MAX; t.width as usize * t.height as usize];
        for (k, p) in t.texel_pixel.iter().enumerate() {
            at_pixel[p[1] as usize * t.width as usize + p[0] as usize] = k as u32;
        }
        // The shape's points: each texel's piece of the surface (its centroid, weighing its
        // area), not its surface point; the texel graph and the colours are the texels'.
        let (area, positions) = texel_pieces(&mesh, &at_pixel, t.width, t.height, &positions);
        let counted = vec![true; positions.len()];
        let face_chart = pre.get::<u32>("mesh_face_chart")?;
        if face_chart.len() != mesh.triangles.len() {
            return Err(Error::input(pre.path(), "mesh_face_chart does not match the mesh"));
        }
        let chart = face.iter().map(|&f| face_chart[f as usize]).collect();
        Ok(OnTexels { positions, offsets: off.to_vec(), neighbours: nb.to_vec(), colours, s, counted, own, at_boundary, area, chart })
    }
}

/// The dot measure of a texture (`img`, the W×H written texture) on a precompute file's texels,
/// continued border texels left out of the dots' shapes.
pub fn of_texture(pre: &crate::precompute::Precompute, img: &crate::synth::image_io::Rgb) -> crate::error::Result<DotMeasure> {
    Ok(shapes_of_texture(pre, img)?.measure())
}

/// [`of_texture`]'s dots one by one (to pool several textures).
pub fn shapes_of_texture(pre: &crate::precompute::Precompute, img: &crate::synth::image_io::Rgb) -> crate::error::Result<Shapes> {
    let o = OnTexels::read(pre, img)?;
    Ok(shapes_inside(&o.positions, &o.offsets, &o.neighbours, &o.colours, o.s, &o.counted, &o.own, &o.at_boundary, &o.area, &o.chart))
}

/// What the measure saw, as a W×H image to look at: dot texels black (continued border texels
/// of a dot dark blue, filled holes dark green), specks (components under [`MIN_TEXELS`]
/// counted texels) red, dots left out at the mesh boundary orange, the ground white, pixels
/// that are no texel mid grey.
pub fn mask(pre: &crate::precompute::Precompute, img: &crate::synth::image_io::Rgb) -> crate::error::Result<crate::synth::image_io::Rgb> {
    let o = OnTexels::read(pre, img)?;
    let seg = segment(&o.offsets, &o.neighbours, &o.colours);
    let mut colour = vec![[1.0f32; 3]; o.positions.len()];
    for c in &seg.components {
        let speck = c.iter().filter(|&&t| o.own[t]).count() < MIN_TEXELS;
        let cut = c.iter().any(|&t| o.at_boundary[t]);
        for &t in c {
            colour[t] = if cut {
                [0.95, 0.55, 0.1]
            } else if speck {
                [0.9, 0.1, 0.1]
            } else if !o.own[t] {
                [0.1, 0.1, 0.6]
            } else if !seg.dot_class[t] {
                [0.1, 0.45, 0.1]
            } else {
                [0.0; 3]
            };
        }
    }
    let t = pre.tables();
    let (w, h) = (t.width as usize, t.height as usize);
    let mut data = vec![0.5f32; w * h * 3];
    for (k, p) in t.texel_pixel.iter().enumerate() {
        let i = (p[1] as usize * w + p[0] as usize) * 3;
        data[i..i + 3].copy_from_slice(&colour[k]);
    }
    Ok(crate::synth::image_io::Rgb { width: w, height: h, data })
}

/// Where one dot stretches, against what could stretch it: its major axis's angle, folded into
/// [0°, 90°] (a line has no sign), to its centre texel's tangent T (0°: along T, 90°: along B),
/// to the image's x axis as the centre's face lays it on the surface (0° or 90°: along a UV
/// axis), and to the direction one pixel step spans the most surface there (the UV map's
/// major stretch); and that map's anisotropy σ1/σ2 (1: conformal) and scale σ1·σ2 over the
/// layout's median (texel area against the median texel's; 1 at the median density).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orientation {
    pub dot: Dot,
    pub to_tangent: f64,
    pub to_u: f64,
    pub to_stretch: f64,
    pub uv_anisotropy: f64,
    pub uv_area: f64,
    /// For a dot a seam crosses ([`Dot::charts`] > 1): the angle to the seam edge nearest its
    /// centre (0°: stretched along the seam, 90°: across it), and that edge's distance from
    /// the centre in texel sizes; NaN for a dot inside one chart.
    pub to_seam: f64,
    pub seam_distance: f64,
}

/// The angle in degrees between two lines (unsigned directions), in [0, 90]; NaN for a zero
/// vector.
pub fn line_angle(a: DVec3, b: DVec3) -> f64 {
    let (la, lb) = (a.length(), b.length());
    if la == 0.0 || lb == 0.0 {
        return f64::NAN;
    }
    (a.dot(b).abs() / (la * lb)).clamp(0.0, 1.0).acos().to_degrees()
}

/// [`shapes_of_texture`]'s dots with their [`Orientation`] (dots without an axis left out).
pub fn orientations(pre: &crate::precompute::Precompute, img: &crate::synth::image_io::Rgb) -> crate::error::Result<Vec<Orientation>> {
    use crate::error::Error;
    let o = OnTexels::read(pre, img)?;
    let shapes = shapes_inside(&o.positions, &o.offsets, &o.neighbours, &o.colours, o.s, &o.counted, &o.own, &o.at_boundary, &o.area, &o.chart);
    let frame = pre.get::<f32>("texel_frame")?;
    let face = pre.get::<u32>("texel_triangle")?;
    if frame.len() != 9 * o.positions.len() {
        return Err(Error::input(pre.path(), "texel_frame does not match the texels"));
    }
    let mesh = pre.mesh();
    let t = pre.tables();
    // The seam edges: manifold edges whose two faces lie in different charts.
    let face_chart = pre.get::<u32>("mesh_face_chart")?;
    let links = mesh.topology().links;
    let mut seams: Vec<[DVec3; 2]> = Vec::new();
    for (f, l) in links.iter().enumerate() {
        for e in 0..3 {
            if let Some((g, _)) = l[e].across() {
                if (g as usize) > f && face_chart.get(g as usize) != face_chart.get(f) {
                    let (a, b) = (mesh.triangles[f][e] as usize, mesh.triangles[f][(e + 1) % 3] as usize);
                    seams.push([mesh.positions[a], mesh.positions[b]]);
                }
            }
        }
    }
    let nearest_seam = |p: DVec3| {
        seams.iter().map(|&[a, b]| {
            let d = b - a;
            let t = if d.length_squared() > 0.0 { ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
            (p.distance(a + d * t), d)
        }).min_by(|x, y| x.0.total_cmp(&y.0))
    };
    let mut areas: Vec<f64> = o.area.clone();
    areas.sort_by(f64::total_cmp);
    let median_area = if areas.is_empty() { 1.0 } else { median(&areas) };
    Ok(shapes
        .dots
        .into_iter()
        .filter(|d| d.axis != DVec3::ZERO)
        .filter_map(|dot| {
            let c = dot.centre;
            let tangent = DVec3::new(frame[9 * c] as f64, frame[9 * c + 1] as f64, frame[9 * c + 2] as f64);
            // A face without surface area has no stretch to compare with.
            let j = pixel_jacobian(&mesh, face[c] as usize, t.width, t.height).filter(|j| j[0].cross(j[1]) != DVec3::ZERO)?;
            let (s1, s2, major) = pixel_stretch(j);
            let (to_seam, seam_distance) = match (dot.charts > 1).then(|| nearest_seam(o.positions[c])).flatten() {
                Some((dist, d)) => (line_angle(dot.axis, d), dist / o.s),
                None => (f64::NAN, f64::NAN),
            };
            Some(Orientation {
                dot,
                to_tangent: line_angle(dot.axis, tangent),
                to_u: line_angle(dot.axis, j[0]),
                to_stretch: line_angle(dot.axis, major),
                uv_anisotropy: s1 / s2,
                uv_area: s1 * s2 / median_area,
                to_seam,
                seam_distance,
            })
        })
        .collect())
}

/// Dots of a known shape painted straight onto texels, no synthesis: the measure's ground
/// truth ([`painted`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Painted {
    /// The balls' centres (world).
    pub centres: Vec<DVec3>,
    /// Per texel RGB in [0, 1]: the dot exemplar's colours
    /// ([`crate::measure::dot_exemplar::DOT`], `GROUND`) mixed by the texel's coverage.
    pub colours: Vec<f32>,
}

/// Round dots painted at texel `positions` (texel size `s`): balls of radius `radius`·s cut by
/// the surface, around centres sampled evenly over the surface by Poisson-disk sampling on the
/// texels (the texels in an order hashed from `seed`, each taken as a centre when it is at
/// least `pitch`·s from every centre taken; then moved off its texel's centre by a hashed
/// offset of up to ½ s per axis, so no dot is digitized symmetrically). A texel's colour is
/// its own 3D position's: coverage clamp(½ + (radius·s − d)/s, 0, 1) at distance d from the
/// nearest centre, the edge antialiased over one texel size as the generated exemplar's
/// (4×4 supersampled) edge is. Continued border texels are painted from their own points like
/// any texel, so a dot a seam crosses is as round on both sides as the surface makes it.
///
/// The measure lays each texel at its straight-line distance from the dot's centre
/// ([`flattened_covariance`]), so a ball's cut is, to it, a disc of radius `radius`·s (less
/// the centre's small offset from the surface) whatever the surface's curvature: a perfect
/// dot, which must measure aspect ≈ 1 crossed by a seam or not.
pub fn painted(positions: &[DVec3], s: f64, radius: f64, pitch: f64, seed: u64) -> Painted {
    let hash = |i: u64, k: u64| {
        let mut z = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k.wrapping_mul(0xBF58_476D_1CE4_E5B9) ^ seed.wrapping_mul(0x94D0_49BB_1331_11EB);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let unit = |i: usize, k: u64| (hash(i as u64, k) >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
    // A uniform grid of cells `pitch`·s wide over the texels: a candidate is checked against
    // the centres of its cell and the 26 around it.
    let cell = (pitch * s).max(f64::MIN_POSITIVE);
    let key = |p: DVec3| [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64];
    let mut grid: std::collections::HashMap<[i64; 3], Vec<DVec3>> = std::collections::HashMap::new();
    let near = |grid: &std::collections::HashMap<[i64; 3], Vec<DVec3>>, p: DVec3, within: f64| {
        let k = key(p);
        let mut best = f64::INFINITY;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for q in grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).into_iter().flatten() {
                        best = best.min(q.distance(p));
                    }
                }
            }
        }
        best < within
    };
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by_key(|&i| hash(i as u64, 3));
    let mut centres = Vec::new();
    for i in order {
        let p = positions[i];
        if !near(&grid, p, pitch * s) {
            let c = p + DVec3::new(unit(i, 0), unit(i, 1), unit(i, 2)) * s;
            grid.entry(key(p)).or_default().push(c);
            centres.push(c);
        }
    }
    // Each texel against the centres of its cell and the 26 around it: they hold every centre
    // within `pitch`·s, and one farther covers nothing (pitch > radius + ½).
    let mut cgrid: std::collections::HashMap<[i64; 3], Vec<DVec3>> = std::collections::HashMap::new();
    for &c in &centres {
        cgrid.entry(key(c)).or_default().push(c);
    }
    use crate::measure::dot_exemplar::{DOT, GROUND};
    let colours = positions
        .iter()
        .flat_map(|&p| {
            let k = key(p);
            let mut d = f64::INFINITY;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        for q in cgrid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).into_iter().flatten() {
                            d = d.min(q.distance(p));
                        }
                    }
                }
            }
            let cover = (0.5 + (radius * s - d) / s).clamp(0.0, 1.0) as f32;
            (0..3).map(move |c| GROUND[c] + cover * (DOT[c] - GROUND[c]))
        })
        .collect();
    Painted { centres, colours }
}

/// Per texel, the piece of the surface its pixel square covers: the square clipped to every
/// UV triangle it overlaps, mapped to the surface through each triangle's UV→3D map. Returns
/// each piece's surface area (world units²) and its centroid on the surface (world; the
/// texel's `fallback` point where the piece has no area). The used texels are exactly the
/// squares some triangle overlaps with positive area (`precompute::texels`), so the pieces
/// tile the surface: each bit of surface is counted once, on whichever side of a seam it lies,
/// at its own place. `at_pixel`: the texel at each pixel (row-major, W×H; `u32::MAX` unused).
pub fn texel_pieces(mesh: &crate::mesh::Mesh, at_pixel: &[u32], width: u32, height: u32, fallback: &[DVec3]) -> (Vec<f64>, Vec<DVec3>) {
    use glam::DVec2;
    let n = fallback.len();
    let (mut area, mut moment) = (vec![0.0f64; n], vec![DVec3::ZERO; n]);
    for f in 0..mesh.triangles.len() {
        let t = crate::precompute::texels::pixel_corners(mesh, f, width, height);
        let d = (t[1] - t[0]).perp_dot(t[2] - t[0]);
        if d == 0.0 || !d.is_finite() {
            continue;
        }
        let p = mesh.triangles[f].map(|v| mesh.positions[v as usize]);
        let world = (p[1] - p[0]).cross(p[2] - p[0]).length() / 2.0;
        let density = world / (d.abs() / 2.0);
        // Pixel-space point → world through the face's barycentrics.
        let to_world = |q: DVec2| {
            let (b1, b2) = ((q - t[0]).perp_dot(t[2] - t[0]) / d, (t[1] - t[0]).perp_dot(q - t[0]) / d);
            p[0] * (1.0 - b1 - b2) + p[1] * b1 + p[2] * b2
        };
        let lo = t[0].min(t[1]).min(t[2]).floor().max(DVec2::ZERO);
        let hi = t[0].max(t[1]).max(t[2]).ceil().min(DVec2::new(width as f64, height as f64));
        // The triangle counter-clockwise in pixel space, its edges as half-planes.
        let tri = if d > 0.0 { [t[0], t[1], t[2]] } else { [t[0], t[2], t[1]] };
        for y in lo.y as usize..hi.y as usize {
            for x in lo.x as usize..hi.x as usize {
                let k = at_pixel[y * width as usize + x];
                if k == u32::MAX {
                    continue;
                }
                let (x0, y0) = (x as f64, y as f64);
                let mut poly = vec![DVec2::new(x0, y0), DVec2::new(x0 + 1.0, y0), DVec2::new(x0 + 1.0, y0 + 1.0), DVec2::new(x0, y0 + 1.0)];
                for e in 0..3 {
                    let (a, b) = (tri[e], tri[(e + 1) % 3]);
                    let side = |q: DVec2| (b - a).perp_dot(q - a);
                    let mut out = Vec::with_capacity(poly.len() + 1);
                    for i in 0..poly.len() {
                        let (c, n) = (poly[i], poly[(i + 1) % poly.len()]);
                        let (sc, sn) = (side(c), side(n));
                        if sc >= 0.0 {
                            out.push(c);
                        }
                        if (sc >= 0.0) != (sn >= 0.0) {
                            out.push(c + (n - c) * (sc / (sc - sn)));
                        }
                    }
                    poly = out;
                    if poly.len() < 3 {
                        break;
                    }
                }
                if poly.len() < 3 {
                    continue;
                }
                // Area and centroid of the clipped polygon (shoelace).
                let (mut a2, mut c) = (0.0, DVec2::ZERO);
                for i in 0..poly.len() {
                    let (u, v) = (poly[i], poly[(i + 1) % poly.len()]);
                    let cr = u.perp_dot(v);
                    a2 += cr;
                    c += (u + v) * cr;
                }
                if a2 <= 0.0 {
                    continue;
                }
                let a = a2 / 2.0 * density;
                area[k as usize] += a;
                moment[k as usize] += to_world(c / (3.0 * a2)) * a;
            }
        }
    }
    let centroid = (0..n).map(|k| if area[k] > 0.0 { moment[k] / area[k] } else { fallback[k] }).collect();
    (area, centroid)
}
