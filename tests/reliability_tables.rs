//! Tables files whose hashes are consistent but whose content is not (issue 14): every broken
//! invariant the engines or writers rely on is refused at open, naming the file and the
//! invariant; and a mutation loop over resealed files (hashes recomputed, so the semantic
//! checks are what is exercised) never panics.

use std::path::{Path, PathBuf};
use surftex::precompute::{compute, file, shapes, Params, Precompute, TangentRule};

fn good_file(dir: &Path) -> PathBuf {
    let p = Params { width: 32, height: 32, levels: 3, tangents: TangentRule::Paper };
    let c = compute(&shapes::cube(2), &p).unwrap();
    let path = dir.join("good.stp");
    file::write(&path, &"ab".repeat(32), &"cd".repeat(32), &p, &c).unwrap();
    path
}

/// Byte range of section `name`'s payload.
fn section(p: &Precompute, name: &str) -> std::ops::Range<usize> {
    let s = p.info(name).unwrap_or_else(|| panic!("no section {name}"));
    s.offset as usize..(s.offset + s.nbytes) as usize
}

/// Open `bytes` (resealed) as a file; the error text if refused.
fn open_resealed(dir: &Path, mut bytes: Vec<u8>) -> Option<String> {
    file::reseal(&mut bytes);
    let path = dir.join("edited.stp");
    std::fs::write(&path, &bytes).unwrap();
    Precompute::open(&path).err().map(|e| {
        assert_eq!(e.exit_code(), 2, "{e}");
        e.to_string()
    })
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn consistent_hashes_with_broken_content_are_refused_naming_the_invariant() {
    let tmp = tempfile::tempdir().unwrap();
    let path = good_file(tmp.path());
    let good = std::fs::read(&path).unwrap();
    assert!(open_resealed(tmp.path(), good.clone()).is_none(), "reseal of a good file must keep it good");
    let p = Precompute::open(&path).unwrap();
    let n0 = p.tables().levels[0].count;
    let r = |name: &str| section(&p, name).start;
    let gutter = p.info("gutter_pixel").unwrap().shape[0] as usize;

    // (what, edit, expected words in the message)
    type Edit = Box<dyn Fn(&mut Vec<u8>, &dyn Fn(&str) -> usize)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("width 2^32-1", Box::new(|b: &mut Vec<u8>, _: &dyn Fn(&str) -> usize| put_u32(b, 24, u32::MAX)), "tables dimension"),
        ("width changed", Box::new(|b: &mut Vec<u8>, _: &dyn Fn(&str) -> usize| put_u32(b, 24, 33)), "meta says"),
        ("height changed", Box::new(|b: &mut Vec<u8>, _: &dyn Fn(&str) -> usize| put_u32(b, 28, 31)), "meta says"),
        ("texel_triangle 0xFFFFFFFF", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("texel_triangle") + 8, u32::MAX)), "texel_triangle"),
        ("representative 0xFFFFFFFF", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("level1_representative"), u32::MAX)), "representative"),
        ("graph offsets", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("level0_graph_offsets") + 4, u32::MAX)), "graph_offsets"),
        ("graph neighbour", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("level0_graph_neighbours"), u32::MAX)), "graph_neighbours"),
        ("chart id", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("mesh_face_chart"), u32::MAX)), "mesh_face_chart"),
        ("tap index", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("level0_tap_index") + 4, u32::MAX)), "tap index out of range"),
        ("pool member duplicated", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            let m = r("pool0_members");
            let first: [u8; 4] = b[m..m + 4].try_into().unwrap();
            b[m + 4..m + 8].copy_from_slice(&first);
        }), "pooling 0"),
        ("texel_pixel duplicated", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            let t = r("texel_pixel");
            let first: [u8; 8] = b[t..t + 8].try_into().unwrap();
            b[t + 8..t + 16].copy_from_slice(&first);
        }), "used by another texel"),
        ("tap weight negative", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("level0_tap_weight")..][..4].copy_from_slice(&(-0.5f32).to_le_bytes())), "outside [0, 1]"),
        ("tap weight above 1", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("level0_tap_weight")..][..4].copy_from_slice(&2f32.to_le_bytes())), "outside [0, 1]"),
        ("tap weight 0", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            // Tap 0 of texel 0, every corner zero.
            b[r("level0_tap_weight")..][..16].fill(0);
        }), "sum to"),
        ("NaN frame", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("texel_frame") + 12..][..4].copy_from_slice(&f32::NAN.to_le_bytes())), "texel_frame"),
        ("NaN position", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("texel_position") + 8..][..8].copy_from_slice(&f64::NAN.to_le_bytes())), "texel_position"),
        ("NaN texel size", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("texel_size")..][..8].copy_from_slice(&f64::NAN.to_le_bytes())), "texel_size"),
        ("negative texel size", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("texel_size")..][..8].copy_from_slice(&(-1f64).to_le_bytes())), "texel_size"),
        ("backward slot dropped", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            // Move one slot of source 0 to source 1: the rows no longer transpose the taps.
            let o = r("level1_back_offsets");
            let v = u32::from_le_bytes(b[o + 4..o + 8].try_into().unwrap());
            put_u32(b, o + 4, v - 1);
        }), "backward"),
        ("gutter pixel on a used texel", Box::new(move |b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            // Texel 0's pixel in place of the last gutter pixel before it in row-major order
            // (or the first one), so the order stays ascending and only the overlap is wrong.
            let (g, t) = (r("gutter_pixel"), r("texel_pixel"));
            let at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as u64;
            let key = |o: usize| at(o + 4) * 32 + at(o);
            let k = (0..gutter).take_while(|&k| key(g + 8 * k) < key(t)).last().unwrap_or(0);
            let texel: [u8; 8] = b[t..t + 8].try_into().unwrap();
            b[g + 8 * k..g + 8 * k + 8].copy_from_slice(&texel);
        }), "is a used texel"),
        ("gutter pixels out of order", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            let g = r("gutter_pixel");
            let (p0, p1): ([u8; 8], [u8; 8]) = (b[g..g + 8].try_into().unwrap(), b[g + 8..g + 16].try_into().unwrap());
            b[g..g + 8].copy_from_slice(&p1);
            b[g + 8..g + 16].copy_from_slice(&p0);
        }), "ascending row-major"),
        ("gutter corner out of range", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| put_u32(b, r("gutter_tap_index"), u32::MAX)), "gutter_tap_index[0][0]"),
        ("gutter weights sum to 0", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| {
            b[r("gutter_tap_index")..][..16].fill(0);
            b[r("gutter_tap_weight")..][..16].fill(0);
        }), "gutter pixel 0's corner weights sum to 0"),
        ("gutter weight NaN", Box::new(|b: &mut Vec<u8>, r: &dyn Fn(&str) -> usize| b[r("gutter_tap_weight") + 4..][..4].copy_from_slice(&f32::NAN.to_le_bytes())), "gutter_tap_weight[0][1]"),
    ];
    for (what, edit, words) in cases {
        let mut b = good.clone();
        edit(&mut b, &r);
        let e = open_resealed(tmp.path(), b).unwrap_or_else(|| panic!("{what}: accepted"));
        assert!(e.contains("edited.stp"), "{what}: {e}");
        assert!(e.contains(words), "{what}: expected {words:?} in {e}");
    }
    assert!(n0 > 10);
    assert!(gutter > 2, "the cube's gutter should have pixels to corrupt");
}

/// The framing bytes no invariant of the tables covers: reserved fields, unused shape
/// dimensions, name padding, the zero gaps and section overlaps (issue 15 item 9). Each edit
/// touches one field of a good file and is resealed (both hashes recomputed), so only the
/// framing check can refuse it; the gap before the payload, which neither hash covers, is
/// refused without resealing too.
#[test]
fn framing_bytes_outside_every_hash_or_resealed_are_checked() {
    let tmp = tempfile::tempdir().unwrap();
    // Two levels: 33 sections, so the section table ends 32 bytes before a multiple of 64
    // and the gap before the payload is not empty.
    let p = Params { width: 32, height: 32, levels: 2, tangents: TangentRule::Paper };
    let c = compute(&shapes::cube(2), &p).unwrap();
    let path = tmp.path().join("good.stp");
    file::write(&path, &"ab".repeat(32), &"cd".repeat(32), &p, &c).unwrap();
    let good = std::fs::read(&path).unwrap();
    let f = Precompute::open(&path).unwrap();
    let h = f.header();
    let table_end = h.header_bytes as usize;
    assert!(table_end % 64 != 0, "the gap before the payload must not be empty for this test");
    let entry_of = |name: &str| 256 + 96 * f.section_infos().iter().position(|s| s.name == name).unwrap();
    let (meta_entry, stats_entry) = (entry_of("meta"), entry_of("stats"));
    let meta = f.info("meta").unwrap().clone();
    let stats = f.info("stats").unwrap().clone();
    assert_eq!(meta.shape.len(), 1);
    assert!(meta.nbytes % 64 != 0, "meta must be followed by padding for this test");

    let u64_at = |b: &mut Vec<u8>, at: usize, v: u64| b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    type Edit = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("header reserved u32", Box::new(|b: &mut Vec<u8>| b[36] = 1), "header reserved field"),
        ("header reserved tail", Box::new(|b: &mut Vec<u8>| b[255] = 1), "header reserved field"),
        ("entry reserved", Box::new(move |b: &mut Vec<u8>| b[stats_entry + 88] = 1), "section stats: reserved field"),
        ("unused shape dimension", Box::new(move |b: &mut Vec<u8>| u64_at(b, meta_entry + 48 + 8, 1)), "section meta: unused shape dimension"),
        ("name padding", Box::new(move |b: &mut Vec<u8>| b[meta_entry + 39] = b'x'), "name not NUL-padded"),
        ("key padding", Box::new(|b: &mut Vec<u8>| {
            b[48 + 10..48 + 64].fill(0);
            b[48 + 63] = b'a';
        }), "key: not NUL-padded"),
        ("gap before the payload", Box::new(move |b: &mut Vec<u8>| b[table_end + 5] = 1), "gap between the section table and the payload"),
        ("padding between sections", Box::new(move |b: &mut Vec<u8>| b[(meta.offset + meta.nbytes) as usize] = 1), "padding between sections"),
        ("file extended by zeros", Box::new(|b: &mut Vec<u8>| {
            let n = b.len() + 64;
            b.resize(n, 0);
            b[40..48].copy_from_slice(&(n as u64).to_le_bytes());
        }), "padded end of the last section"),
        ("sections overlap", Box::new(move |b: &mut Vec<u8>| u64_at(b, stats_entry + 72, meta.offset)), "overlap"),
    ];
    for (what, edit, words) in cases {
        let mut b = good.clone();
        edit(&mut b);
        assert_ne!(b, good, "{what}: no edit");
        let e = open_resealed(tmp.path(), b).unwrap_or_else(|| panic!("{what}: accepted"));
        assert!(e.contains("edited.stp") && e.contains("corrupt precompute file"), "{what}: {e}");
        assert!(e.contains(words), "{what}: expected {words:?} in {e}");
    }
    // Neither hash covers the gap: without resealing, it is still refused, and by the
    // framing check (the hashes still match).
    let mut b = good.clone();
    b[table_end] = 0xFF;
    let bad = tmp.path().join("gap.stp");
    std::fs::write(&bad, &b).unwrap();
    let e = Precompute::open(&bad).err().expect("a non-zero gap byte was accepted");
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains(&format!("non-zero byte at {table_end} in the gap")), "{e}");
    assert!(stats.offset > meta.offset);
}

/// Deterministic xorshift: the mutation loop's inputs are the same on every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn resealed_mutants_never_panic_and_refusals_are_input_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let path = good_file(tmp.path());
    let good = std::fs::read(&path).unwrap();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut refused, mut accepted) = (0, 0);
    let n = surftex_fuzz_budget(2_000);
    for _ in 0..n {
        let mut b = good.clone();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(b.len());
            match rng.below(4) {
                0 => b[at] ^= 1 << rng.below(8),
                1 => b[at] = 0xFF,
                2 => b[at] = 0,
                _ => {
                    let v = [0u32, 1, u32::MAX, 0x7FC0_0000, 0x3F80_0000][rng.below(5)];
                    let at = at & !3;
                    if at + 4 <= b.len() {
                        put_u32(&mut b, at, v);
                    }
                }
            }
        }
        match open_resealed(tmp.path(), b) {
            Some(_) => refused += 1,
            None => accepted += 1,
        }
    }
    assert!(refused > n / 4, "{refused} refused, {accepted} accepted");
}

fn surftex_fuzz_budget(default: usize) -> usize {
    std::env::var("SURFTEX_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}
