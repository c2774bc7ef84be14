//! Coarse-to-fine synthesis: the plan of scales, the learning-rate rule across them, and the
//! coarser tables of the same unwrapped mesh, obtained through the cache.
//!
//! A plan is a list of (resolution, steps), coarsest first, the last being the precompute's own
//! resolution. Steps are counted globally (the checkpoint's `step`, the rows of `loss.csv`).
//!
//! Optimizers ([`default_optimizers`]): by default Adam at the coarser scales and L-BFGS
//! (`super::lbfgs`) at the finest; `--optimizer` sets them (one for all, or one per scale).
//! Every scale starts its optimizer afresh. With L-BFGS at the finest scale the preset ends
//! below the 500-step single-scale loss at 512² (bunny: pebbles 0.956x, starry_night 0.686x)
//! in 0.21x of the stop-13 baseline's CPU seconds, about 0.30x of a baseline re-timed beside
//! it (docs/synth.md); the rate rule below is Adam's.
//!
//! Steps: [`preset_steps`] is `--pyramid`'s plan, [`PRESET_STEPS`] cut at the finest scale
//! where the plan's work would pass [`PRESET_WORK`] (every 512² table keeps 150,40,130; the
//! bunny at 1024² runs 150,40,60, about 13 min on 2 Zen 3 cores instead of ~24).
//!
//! Learning-rate rule. A single-scale run keeps the reference schedule unchanged (`--lr`,
//! halved after each of `--milestones`, default 200,400). In a run of several scales every
//! scale restarts Adam (fresh moments: the texels it starts from are new variables) at the full
//! `--lr`; the coarser scales keep it to their end, and the finest scale halves it after each of
//! `--milestones` counted in its own steps (default [`FINEST_MILESTONES`], 100: for the
//! 120 finest steps of stop 13's preset, one halving at 5/6 of them). The milestones are step counts,
//! never fractions of the finest scale's step count, so a run whose last scale is extended on `--resume` follows the same rates as an
//! uninterrupted one; the milestones are in the checkpoint's fingerprint.
//!
//! Why (docs/synth.md, "Coarse to fine"): the coarser scales only have to form the large
//! structures the finest scale starts from, and every decay of theirs measured so far ended
//! worse (bunny 256², pebbles: every scale decayed to a quarter inside it, 1.32-1.36x the
//! single-scale loss, against 1.13x at the full rate). The finest scale at the full rate to its
//! end is not safe at 512²: starry_night's spiked 25x at its step ~92 (Adam at 0.1 with nothing
//! decaying it) and had not recovered by the end (1.55x). Halving late, as the reference does,
//! removes that spike, at a price: each halving also halves the descent there, the finest
//! scale being still limited by how far Adam gets. Halvings at 60 and 100 ended 1.25x / 1.28x
//! the single-scale loss (pebbles / starry_night, 512², unwrap format 4), the full rate 1.38x
//! on starry_night (a spike at the end), one halving at 100 1.15x / 1.08x, in 0.27-0.28x of
//! the single-scale CPU seconds.

use super::transfer::Layout;
use crate::cache::{self, Entry};
use crate::error::{Error, Result};
use crate::precompute::{self, stage::FILE_NAME, Params, Precompute};
use std::path::{Path, PathBuf};

/// The `--pyramid` preset: quarter, half and full resolution with these steps. Per texel a
/// step costs about the same at every resolution, and the coarser scales hold about 7 % and
/// 26 % of the finest scale's texels (the bunny, 256² and 512²): 150·0.07 + 40·0.26 + 130 ≈ 151
/// finest-scale steps, under a third of the 500 single-scale ones with room for the per-scale
/// set-up. The coarsest scale flattens out after ~100 steps (its loss falls 1.3x from step 50
/// to 150), so steps there buy little; the finest scale's loss is still falling at its end, so
/// the budget goes there. With L-BFGS at the finest scale, 40 steps at the middle one instead
/// of 80 and 130 finest instead of 120 end lower in less time (512², pebbles 1.7619e6 in 391.7
/// CPU s against 1.7632e6 in 418.4; starry_night 2.0807e6 in 398.0 against 2.1019e6 in 420.8).
pub const PRESET_STEPS: [usize; 3] = [150, 40, 130];

/// The most work the `--pyramid` preset plans, in texel-steps (one step of one texel, at any
/// scale): past it the finest scale's steps are cut ([`preset_steps`]). A step costs about the
/// same per texel at every scale (stop 24, Zen 3, 2 threads, idle: 11.2 µs per texel at 256²,
/// 11.9 at 512², 13.7 at 1024²), so the work is the run's time up to a machine's speed; this
/// cap keeps the bunny at 1024² (718,734 texels) to 150,40,60 steps, ≈ 774 s on those 2 cores
/// by their idle s/step (the goal: under 15 min; 60 rather than the ~70 that would just fit,
/// because idle runs of one step spread ±12 %), and never binds at 512² (at most 262,144
/// texels there: 39.2M texel-steps), where the preset stays 150,40,130. The price, measured
/// (docs/synth.md, "1024², stop 24"): the cut ends at 1.298× the uncut preset's loss (pebbles,
/// 2.0428e6 against 1.5737e6, Zen 3), the finest scale's L-BFGS still falling ~7 % per 10 steps there.
pub const PRESET_WORK: f64 = 5.75e7;

/// The fewest finest-scale steps the preset cuts to: at 2048² the cap would leave the finest
/// scale about one step (its coarser scales alone nearly fill it), and no size reaches the time
/// goal there, so the finest scale keeps as many steps as at 1024², where they were measured.
pub const PRESET_MIN_FINEST: usize = 60;
const _: () = assert!(PRESET_MIN_FINEST <= PRESET_STEPS[2]);

/// The preset's steps for tables at `finest`² with `texels` level-0 texels: [`PRESET_STEPS`],
/// the finest scale cut to what [`PRESET_WORK`] leaves after the coarser scales (at least
/// [`PRESET_MIN_FINEST`]). A coarser scale at resolution r holds about (r / finest)² of the
/// finest scale's texels (the bunny: 6.8 % and 25.8 % at ¼ and ½), so its steps count as that
/// share of a finest step. Only the finest scale is cut: its L-BFGS has no schedule, so its
/// first k steps are the same whatever its step count, and a cut run extended with
/// `--resume --pyramid --steps 150,40,130` gives the bytes of the uncut preset (the coarser
/// scales' steps are in the checkpoint's fingerprint, the finest's are not).
pub fn preset_steps(finest: u32, texels: usize) -> Vec<usize> {
    let n = texels.max(1) as f64;
    let share = |r: u32| (r as f64 / finest.max(1) as f64).powi(2);
    let coarse: f64 = PRESET_STEPS[0] as f64 * share(finest / 4) + PRESET_STEPS[1] as f64 * share(finest / 2);
    let room = (PRESET_WORK / n - coarse).floor();
    let last = PRESET_STEPS[2];
    // Below `last` either way: the floor is under it.
    let cut = if room >= last as f64 { last } else { (room.max(0.0) as usize).max(PRESET_MIN_FINEST) };
    vec![PRESET_STEPS[0], PRESET_STEPS[1], cut]
}

/// The default `--milestones` of a run of several scales: the finest scale's rate halves after
/// these of its own steps (the coarser scales keep the full rate). Absolute step counts, not
/// fractions of the finest scale's steps, so the rule never depends on how many steps the
/// finest scale has: a run whose last scale grows on `--resume` follows the same rates as an
/// uninterrupted one (the milestones themselves are in the checkpoint's fingerprint). One late
/// halving, at the preset's finest step 100 of 120: the full rate descends fastest but spikes
/// late (starry_night at 512²), halvings at 60 and 100 slow the descent (pebbles at 1024²:
/// 1.11x the full rate's loss); at 512² one halving at 100 ends lower than both (docs/synth.md).
pub const FINEST_MILESTONES: [usize; 1] = [100];

/// The default `--optimizer` of a run of several scales: Adam at the coarser scales (with the
/// full rate, as before), L-BFGS at the finest. At 512² (bunny, 150,80,120 steps, the preset's before) L-BFGS at
/// the finest scale ends far below Adam there (finest step 100: pebbles 1.854e6 against Adam's
/// 2.199e6, starry_night 2.372e6 against 3.520e6), and L-BFGS at every scale ended a little
/// higher than Adam at the coarser ones (pebbles 1.869e6 at finest step 100; the coarse scales
/// only form the large structures). docs/synth.md, "Coarse to fine".
pub fn default_optimizers(scales: usize) -> Vec<super::Optimizer> {
    (0..scales).map(|k| if k + 1 == scales { super::Optimizer::Lbfgs } else { super::Optimizer::Adam }).collect()
}

/// The smallest resolution a scale may have.
pub const MIN_RESOLUTION: u32 = 16;

/// Resolutions and steps per scale, coarsest first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub resolutions: Vec<u32>,
    pub steps: Vec<usize>,
}

impl Plan {
    /// One scale: the ordinary run.
    pub fn single(resolution: u32, steps: usize) -> Plan {
        Plan { resolutions: vec![resolution], steps: vec![steps] }
    }

    /// The `--pyramid` preset for tables at `finest`² with `texels` level-0 texels: finest/4,
    /// finest/2, finest, with `steps` or else [`preset_steps`].
    pub fn preset(finest: u32, texels: usize, steps: Option<&[usize]>) -> Plan {
        Plan { resolutions: vec![finest / 4, finest / 2, finest], steps: steps.map_or_else(|| preset_steps(finest, texels), <[usize]>::to_vec) }
    }

    pub fn len(&self) -> usize {
        self.resolutions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.resolutions.is_empty()
    }

    /// Steps of the whole run.
    pub fn total(&self) -> usize {
        self.steps.iter().sum()
    }

    /// Global step at which scale `i` starts.
    pub fn start(&self, i: usize) -> usize {
        self.steps[..i].iter().sum()
    }

    /// Global step at which scale `i` ends (exclusive).
    pub fn end(&self, i: usize) -> usize {
        self.start(i) + self.steps[i]
    }

    /// The scale global step `step` runs at (the last one past the end).
    pub fn scale_of(&self, step: usize) -> usize {
        (0..self.len()).find(|&i| step < self.end(i)).unwrap_or(self.len() - 1)
    }

    /// Check the plan against the tables' own resolution (`finest`). `what` names the option
    /// for the error.
    pub fn check(&self, finest: u32, what: &str) -> Result<()> {
        let bad = |m: String| Err(Error::input(what, m));
        if self.is_empty() || self.steps.len() != self.len() {
            return bad(format!("{} resolutions but {} step counts", self.len(), self.steps.len()));
        }
        if self.resolutions.last() != Some(&finest) {
            return bad(format!(
                "the last scale must be the precompute's own resolution {finest}, not {}",
                self.resolutions.last().copied().unwrap_or(0)
            ));
        }
        if self.resolutions.windows(2).any(|w| w[0] >= w[1]) {
            return bad(format!("resolutions must grow: {:?}", self.resolutions));
        }
        if self.len() > 1 {
            if let Some(r) = self.resolutions.iter().find(|&&r| r < MIN_RESOLUTION) {
                return bad(format!("resolution {r} is below {MIN_RESOLUTION}"));
            }
            if let Some(i) = self.steps.iter().position(|&s| s == 0) {
                return bad(format!("scale {} ({}²) has 0 steps", i + 1, self.resolutions[i]));
            }
        }
        Ok(())
    }

    /// The learning rate of global step `step` (see the module comment for the rule): one
    /// scale, the reference schedule; several, the full `lr` at every coarser scale and, at the
    /// finest, `lr` halved after each of `milestones` counted in the finest scale's own steps.
    pub fn lr(&self, lr: f64, milestones: &[usize], step: usize) -> f64 {
        if self.len() == 1 {
            return super::adam::scheduled_lr(lr, milestones, step);
        }
        let last = self.len() - 1;
        if self.scale_of(step) < last {
            return lr;
        }
        super::adam::scheduled_lr(lr, milestones, step - self.start(last))
    }
}

/// Parse a comma-separated list of positive numbers for option `what`.
pub fn parse_list<T: std::str::FromStr>(s: &str, what: &str) -> Result<Vec<T>> {
    s.split(',')
        .map(|x| x.trim().parse::<T>().map_err(|_| Error::input(what, format!("not a number: {x:?}"))))
        .collect()
}

/// The cache root a precompute file came from: `<root>/precompute/<key>/tables.stp` gives
/// `<root>`; a file elsewhere gives `fallback` (`--cache-dir`, `$SURFTEX_CACHE`, `./cache`).
pub fn cache_root_of(tables: &Path, fallback: Option<&Path>) -> PathBuf {
    if fallback.is_none() {
        let entry = tables.parent();
        let stage = entry.and_then(Path::parent);
        if stage.and_then(Path::file_name).is_some_and(|n| n == "precompute") {
            if let Some(root) = stage.and_then(Path::parent) {
                return root.to_path_buf();
            }
        }
    }
    cache::cache_root(fallback)
}

/// The tables' parameters, as the file's header records them.
pub fn params_of(pre: &Precompute) -> Params {
    let h = pre.header();
    // The header holds the tangent rule's kind only; its parameters (a smooth field's
    // curvature weight, a direction) are in meta's `tangents` spec. Without a readable spec the
    // kind's defaults stand, and the key check in `tables_at` refuses a mismatch.
    let tangents = pre
        .meta()
        .get("tangents")
        .and_then(|v| v.as_str())
        .and_then(|spec| crate::precompute::TangentRule::parse_spec(spec).ok())
        .unwrap_or(h.tangents);
    Params { width: h.width, height: h.height, levels: h.levels as usize, tangents }
}

/// The tables of the same unwrapped mesh at `resolution`², from the cache entry precompute
/// would use (same upstream key, same parameters but the resolution), computed with the
/// library's precompute (from the mesh the tables file stores) when missing, saying so to
/// `progress`. Returns the file's path.
pub fn tables_at(pre: &Precompute, resolution: u32, cache_root: &Path, progress: &dyn crate::stage::Progress) -> Result<PathBuf> {
    let h = pre.header();
    let own = params_of(pre);
    // The file must be one precompute keyed: then the same rule gives the other resolutions'
    // entries. A file keyed otherwise (written by hand, an older layout) cannot be matched.
    if precompute::stage::key(&h.upstream, &own) != h.key {
        return Err(Error::input(
            pre.path(),
            "its cache key is not precompute's for its own parameters, so the coarser tables of the same mesh cannot be found (make it with `precompute`)",
        ));
    }
    if h.width != h.height {
        return Err(Error::input(pre.path(), format!("--scales needs square tables, these are {}x{}", h.width, h.height)));
    }
    let params = Params { width: resolution, height: resolution, ..own };
    let key = precompute::stage::key(&h.upstream, &params);
    let entry = Entry::lock(cache_root, "precompute", &key)?;
    let path = entry.path(FILE_NAME);
    if entry.has_all(&[FILE_NAME]) {
        match Precompute::open(&path) {
            Ok(_) => return Ok(path),
            Err(e) => progress.note(&format!("synth: {e}; recomputing")),
        }
    }
    progress.note(&format!("synth: computing the {resolution}x{resolution} tables of the same mesh (cached as {})", path.display()));
    let t = std::time::Instant::now();
    let c = precompute::compute(&pre.mesh(), &params).map_err(|e| match e {
        Error::Internal(m) => Error::input(pre.path(), m),
        e => e,
    })?;
    precompute::file::write(&path, &key, &h.upstream, &params, &c)?;
    progress.note(&format!("synth: {} texels at {resolution}x{resolution} in {:.1} s", c.tables.texel_pixel.len(), t.elapsed().as_secs_f64()));
    Ok(path)
}

/// UV chart of each used level-0 texel of `pre` (its triangle's chart).
pub fn texel_charts(pre: &Precompute) -> Result<Vec<u32>> {
    let tri = pre.get::<u32>("texel_triangle")?;
    let chart = pre.get::<u32>("mesh_face_chart")?;
    tri.iter()
        .map(|&f| chart.get(f as usize).copied().ok_or_else(|| Error::input(pre.path(), "texel triangle out of range")))
        .collect()
}

/// The layout [`super::transfer::transfer`] needs for `pre`, with `charts` from
/// [`texel_charts`].
pub fn layout<'a>(pre: &'a Precompute, charts: &'a [u32]) -> Layout<'a> {
    let t = pre.tables();
    Layout { width: t.width, height: t.height, pixel: t.texel_pixel, chart: charts }
}

/// Texel size (mesh units per texel) of the tables' level 0.
pub fn texel_size(pre: &Precompute) -> Result<f64> {
    pre.get::<f64>("texel_size")?
        .first()
        .copied()
        .filter(|s| s.is_finite() && *s > 0.0)
        .ok_or_else(|| Error::input(pre.path(), "has no texel size"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_steps_scales_and_learning_rates() {
        let p = Plan { resolutions: vec![64, 128, 256], steps: vec![500, 250, 100] };
        p.check(256, "--scales").unwrap();
        assert_eq!((p.total(), p.start(1), p.end(1)), (850, 500, 750));
        assert_eq!((p.scale_of(0), p.scale_of(499), p.scale_of(500), p.scale_of(849), p.scale_of(850)), (0, 0, 1, 2, 2));
        let ms = [200, 400];
        // The coarser scales keep the full rate whatever the milestones...
        assert!((0..750).all(|s| p.lr(0.1, &ms, s) == 0.1));
        // ...the finest restarts at it and halves after the milestones of its own steps.
        let fm = [60, 100];
        assert_eq!(p.lr(0.1, &fm, 499), 0.1);
        assert_eq!(p.lr(0.1, &fm, 750), 0.1);
        assert_eq!(p.lr(0.1, &fm, 750 + 59), 0.1);
        assert_eq!(p.lr(0.1, &fm, 750 + 60), 0.05);
        assert_eq!(p.lr(0.1, &fm, 750 + 99), 0.05);
        assert_eq!(p.lr(0.1, &fm, 750 + 100), 0.025);
        // Past the plan's end (a last scale grown on --resume): the same rule, no other rate.
        assert_eq!(p.lr(0.1, &fm, 750 + 400), 0.025);
        // A milestone at 0: the finest scale restarts at half the rate.
        assert_eq!((p.lr(0.1, &[0], 749), p.lr(0.1, &[0], 750)), (0.1, 0.05));
        // The preset with its default milestone: full rate but for the finest scale's last
        // 30 steps (0.05 from its step 100).
        let q = Plan::preset(512, 185_511, None);
        let rates: Vec<f64> = (0..q.total()).map(|s| q.lr(0.1, &FINEST_MILESTONES, s)).collect();
        assert!(rates[..190 + 100].iter().all(|&r| r == 0.1));
        assert!(rates[190 + 100..].iter().all(|&r| r == 0.05));
        // One scale: the reference schedule, untouched.
        let s = Plan::single(256, 500);
        assert_eq!((s.lr(0.1, &ms, 199), s.lr(0.1, &ms, 200), s.lr(0.1, &ms, 450)), (0.1, 0.05, 0.025));
        assert!(Plan { resolutions: vec![64, 128], steps: vec![5, 5] }.check(256, "x").is_err());
        assert!(Plan { resolutions: vec![128, 64, 256], steps: vec![5, 5, 5] }.check(256, "x").is_err());
        assert!(Plan { resolutions: vec![8, 256], steps: vec![5, 5] }.check(256, "x").is_err());
        assert!(Plan { resolutions: vec![64, 256], steps: vec![0, 5] }.check(256, "x").is_err());
        assert_eq!(Plan::preset(512, 185_511, None).resolutions, vec![128, 256, 512]);
    }
}
