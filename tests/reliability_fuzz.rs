//! Mutation fuzzing of every reader of user input (issue 14): OBJ, glTF/GLB through both callers
//! (the mesh loader and render), the tables file (raw, and resealed so that the semantic checks
//! are what is exercised), safetensors / ONNX / pickle weights, style images.
//!
//! Each input must end in Ok or an input error (exit status 2): a panic, an internal error or
//! more than 10 s on one input fails the test, and the input is saved under
//! `tests/fuzz_corpus/<reader>/` (the persistent corpus: every file there is a seed of later
//! runs, so a fixed failure stays a regression test).
//!
//! CI (`cargo test`) runs `SURFTEX_FUZZ_CASES` inputs per reader (default 10,000), each test
//! printing its count. `make fuzz FUZZ_SECONDS=N` runs the ignored `fuzz_for_seconds` per
//! reader for N seconds each (`SURFTEX_FUZZ_READER`, `SURFTEX_FUZZ_SECONDS`); the Makefile runs
//! it under `ulimit -v` (2 GB). cargo-fuzz is not installed on the project's machines and needs
//! nightly flags (`-Z sanitizer`, reachable on stable only through `RUSTC_BOOTSTRAP=1`), so the
//! loop is hand-rolled over a deterministic generator and runs in the ordinary test harness.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// xorshift64*: deterministic, so a CI failure reproduces.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const INTERESTING_U32: [u32; 10] = [0, 1, 2, 3, 0x7F, 0x80, 0xFFFF, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF];
const INTERESTING_NUM: [&str; 12] = ["0", "1", "-1", "3", "4", "11", "255", "65535", "2147483648", "4294967295", "1e308", "0.5"];

/// One mutation of `b` (seeds for splicing in `pool`).
fn mutate(rng: &mut Rng, b: &mut Vec<u8>, pool: &[Vec<u8>]) {
    if b.is_empty() {
        b.push(rng.next() as u8);
        return;
    }
    let at = rng.below(b.len());
    match rng.below(9) {
        0 => b[at] ^= 1 << rng.below(8),
        1 => b[at] = [0u8, 0xFF, 0x7F, 0x80, b'{', b'0'][rng.below(6)],
        2 => {
            let v = INTERESTING_U32[rng.below(INTERESTING_U32.len())].to_le_bytes();
            let end = (at + 4).min(b.len());
            b[at..end].copy_from_slice(&v[..end - at]);
        }
        3 => b.truncate(at),
        4 => {
            let len = rng.below(64.min(b.len() - at)) + 1;
            b.drain(at..at + len.min(b.len() - at));
        }
        5 => {
            let len = rng.below(64.min(b.len() - at)) + 1;
            let chunk: Vec<u8> = b[at..(at + len).min(b.len())].to_vec();
            let to = rng.below(b.len());
            b.splice(to..to, chunk);
        }
        6 => {
            let n = rng.below(16) + 1;
            let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            b.splice(at..at, bytes);
        }
        7 if !pool.is_empty() => {
            let other = &pool[rng.below(pool.len())];
            if !other.is_empty() {
                let from = rng.below(other.len());
                let len = rng.below(256.min(other.len() - from)) + 1;
                let end = (at + len).min(b.len());
                b.splice(at..end, other[from..from + len].iter().copied());
            }
        }
        _ => {
            // A number in ASCII text (OBJ, glTF JSON) replaced by an interesting one.
            if let Some(start) = (at..b.len()).find(|&i| b[i].is_ascii_digit()) {
                let end = (start..b.len()).find(|&i| !b[i].is_ascii_digit() && b[i] != b'.').unwrap_or(b.len());
                let n = INTERESTING_NUM[rng.below(INTERESTING_NUM.len())];
                b.splice(start..end, n.bytes());
            }
        }
    }
}

/// A GLB's JSON chunk and binary chunk, or None.
fn glb_parts(b: &[u8]) -> Option<(Vec<u8>, Vec<u8>)> {
    let u = |o: usize| b.get(o..o + 4).map(|s| u32::from_le_bytes(s.try_into().unwrap()) as usize);
    let jl = u(12)?;
    let json = b.get(20..20 + jl)?.to_vec();
    let bl = u(20 + jl)?;
    let bin = b.get(28 + jl..28 + jl + bl)?.to_vec();
    Some((json, bin))
}

fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut j = json.to_vec();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + j.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// A reader under test: its name, its seeds, how to mutate one, how to run one.
struct Reader {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    /// A structured mutation on top of the byte ones (e.g. GLB JSON edits with valid framing).
    structured: Option<fn(&mut Rng, &[u8]) -> Vec<u8>>,
    /// Post-processing after mutation (e.g. resealing a tables file's hashes).
    fixup: Option<fn(&mut Vec<u8>)>,
    run: Box<dyn Fn(&[u8]) -> surftex::Result<()>>,
}

fn corpus_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus").join(name)
}

/// Run `r` on `cases` inputs (or until `deadline`); panics on the first input that panics,
/// gives an internal error or takes more than 10 s. Returns the counts.
fn fuzz(r: &Reader, cases: usize, deadline: Option<Instant>, seed: u64) -> (usize, usize, usize) {
    let mut seeds = r.seeds.clone();
    if let Ok(rd) = std::fs::read_dir(corpus_dir(r.name)) {
        let mut extra: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
        extra.sort();
        seeds.extend(extra.iter().filter_map(|p| std::fs::read(p).ok()));
    }
    let mut rng = Rng(seed ^ 0x9E37_79B9_7F4A_7C15);
    let started = Instant::now();
    let last = std::env::var_os("SURFTEX_FUZZ_LAST").map(PathBuf::from);
    let (mut n, mut ok, mut refused) = (0, 0, 0);
    loop {
        if deadline.map_or(n >= cases, |d| Instant::now() >= d) {
            break;
        }
        let base = &seeds[n % seeds.len()];
        let mut input = match r.structured {
            Some(f) if rng.below(2) == 0 => f(&mut rng, base),
            _ => base.clone(),
        };
        // The seeds themselves first, then 1–4 stacked mutations.
        if n >= seeds.len() {
            for _ in 0..1 + rng.below(4) {
                mutate(&mut rng, &mut input, &seeds);
            }
        }
        if let Some(f) = r.fixup {
            f(&mut input);
        }
        // An allocation failure or a stack overflow aborts the process before it can save the
        // input: with SURFTEX_FUZZ_LAST set (make fuzz), each input is written there first.
        if let Some(last) = &last {
            let _ = std::fs::write(last, &input);
        }
        let t = Instant::now();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (r.run)(&input)));
        let took = t.elapsed();
        let failure = match &outcome {
            Err(p) => Some(format!(
                "panicked: {}",
                p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default()
            )),
            Ok(Err(e)) if e.exit_code() != 2 => Some(format!("exit {}: {e}", e.exit_code())),
            Ok(Err(e)) if e.to_string().contains("parser gave up") && r.name != "obj" => Some(format!("caught panic: {e}")),
            _ if took > Duration::from_secs(10) => Some(format!("took {took:?}")),
            _ => None,
        };
        if let Some(why) = failure {
            let dir = corpus_dir(r.name);
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("crash-{}", blake3::hash(&input).to_hex()));
            let _ = std::fs::write(&file, &input);
            panic!("{} input {n} {why} (saved as {})", r.name, file.display());
        }
        match outcome {
            Ok(Ok(())) => ok += 1,
            _ => refused += 1,
        }
        n += 1;
    }
    eprintln!("fuzz {}: {n} inputs, {ok} read, {refused} refused as input errors, 0 failures ({:.1} s)", r.name, started.elapsed().as_secs_f64());
    (n, ok, refused)
}

fn fixture(rel: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(rel)).unwrap()
}

fn obj_text(m: &surftex::mesh::Mesh) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::new();
    for p in &m.positions {
        writeln!(s, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for (k, t) in m.triangles.iter().enumerate() {
        if k % 2 == 0 {
            writeln!(s, "vt 0.{k} 0.5\nf {}/1 {}/1 {}/1", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
        } else {
            writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
        }
    }
    s.into_bytes()
}

fn glb_seeds() -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gltf");
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "glb")).collect();
    names.sort();
    // The valid files five times over: most mutants should start from a readable file.
    names
        .iter()
        .flat_map(|p| {
            let b = std::fs::read(p).unwrap();
            let copies = if p.file_name().unwrap().to_string_lossy().starts_with("ok-") { 5 } else { 1 };
            std::iter::repeat_n(b, copies)
        })
        .collect()
}

/// Edit one number of the GLB's JSON and re-frame it, so the mutation reaches the reader's
/// semantic checks instead of the container's.
fn glb_json_edit(rng: &mut Rng, base: &[u8]) -> Vec<u8> {
    let Some((mut json, bin)) = glb_parts(base) else { return base.to_vec() };
    for _ in 0..1 + rng.below(3) {
        let digits: Vec<usize> = (0..json.len()).filter(|&i| json[i].is_ascii_digit() && (i == 0 || !json[i - 1].is_ascii_digit())).collect();
        if digits.is_empty() {
            break;
        }
        let start = digits[rng.below(digits.len())];
        let end = (start..json.len()).find(|&i| !json[i].is_ascii_digit() && json[i] != b'.').unwrap_or(json.len());
        let n = INTERESTING_NUM[rng.below(INTERESTING_NUM.len())];
        json.splice(start..end, n.bytes());
    }
    glb(&json, &bin)
}

fn small_tables() -> Vec<u8> {
    use surftex::precompute::{compute, file, shapes, Params, TangentRule};
    let p = Params { width: 12, height: 12, levels: 2, tangents: TangentRule::Paper };
    let c = compute(&shapes::cube(1), &p).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("t.stp");
    file::write(&path, &"ab".repeat(32), &"cd".repeat(32), &p, &c).unwrap();
    std::fs::read(&path).unwrap()
}

fn image_seeds() -> Vec<Vec<u8>> {
    let img = image::RgbImage::from_fn(24, 16, |x, y| image::Rgb([(x * 10) as u8, (y * 15) as u8, ((x ^ y) * 7) as u8]));
    [image::ImageFormat::Png, image::ImageFormat::Jpeg]
        .iter()
        .map(|&f| {
            let mut v = std::io::Cursor::new(Vec::new());
            img.write_to(&mut v, f).unwrap();
            v.into_inner()
        })
        .collect()
}

/// Run a path-taking reader on bytes: written to a file in a temp dir that lives as long as
/// the closure.
fn via_file(name: &'static str, read: impl Fn(&Path, &Path) -> surftex::Result<()> + 'static) -> Box<dyn Fn(&[u8]) -> surftex::Result<()>> {
    // In memory where the system has a tmpfs: one file write per input.
    let dir = tempfile::tempdir_in("/dev/shm").or_else(|_| tempfile::tempdir()).unwrap();
    Box::new(move |b: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, b).unwrap();
        read(&p, dir.path())
    })
}

fn weights_import(src: &Path, _dir: &Path) -> surftex::Result<()> {
    surftex::weights::check_importable(src, surftex::weights::Widths::Reduced).map(|_| ())
}

fn reader(name: &str) -> Reader {
    use surftex::limits::Limits;
    match name {
        "obj" => Reader {
            name: "obj",
            seeds: vec![obj_text(&surftex::precompute::shapes::cube(1)), b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3 4\n".to_vec()],
            structured: None,
            fixup: None,
            run: Box::new(|b| surftex::mesh::parse_bytes(b, Path::new("fuzz.obj"), surftex::mesh::Format::Obj, None).map(|_| ())),
        },
        "gltf" => Reader {
            name: "gltf",
            seeds: glb_seeds(),
            structured: Some(glb_json_edit),
            fixup: None,
            run: Box::new(|b| surftex::mesh::parse_bytes(b, Path::new("fuzz.glb"), surftex::mesh::Format::Gltf, None).map(|_| ())),
        },
        "render" => Reader {
            name: "render",
            seeds: glb_seeds(),
            structured: Some(glb_json_edit),
            fixup: None,
            run: Box::new(|b| surftex::render::scene::gltf_from_bytes(b, Path::new("fuzz.glb"), None).map(|_| ())),
        },
        "tables_raw" => Reader {
            name: "tables_raw",
            seeds: vec![small_tables()],
            structured: None,
            fixup: None,
            run: via_file("t.stp", |p, _| surftex::precompute::Precompute::open(p).map(|_| ())),
        },
        "tables" => Reader {
            name: "tables",
            seeds: vec![small_tables()],
            structured: None,
            fixup: Some(|b: &mut Vec<u8>| surftex::precompute::file::reseal(b)),
            run: via_file("t.stp", |p, _| {
                let f = surftex::precompute::Precompute::open(p)?;
                // What synth and the exporters then read must not fail either.
                let _ = f.mesh();
                let _ = f.stats();
                let t = f.tables();
                surftex::synth::image_io::dilated_texture(&t, &vec![0.5; t.texel_pixel.len() * 3]);
                Ok(())
            }),
        },
        "safetensors" => Reader {
            name: "safetensors",
            seeds: vec![fixture("weights/vgg19_r32_timm.safetensors"), {
                let tmp = tempfile::tempdir().unwrap();
                let p = tmp.path().join("n.safetensors");
                let opts = surftex::weights::ImportOptions { widths: surftex::weights::Widths::Reduced, ..Default::default() };
                surftex::weights::import_with(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/weights/vgg16_r32.onnx"), &p, &opts).unwrap();
                std::fs::read(&p).unwrap()
            }],
            structured: None,
            fixup: None,
            run: via_file("w.safetensors", |p, dir| {
                surftex::weights::native::read(p, surftex::weights::Widths::Reduced).map(|_| ()).or_else(|_| weights_import(p, dir))
            }),
        },
        "onnx" => Reader {
            name: "onnx",
            seeds: vec![fixture("weights/vgg16_r32.onnx"), fixture("weights/vgg16_r32_f16.onnx")],
            structured: None,
            fixup: None,
            run: via_file("w.onnx", weights_import),
        },
        "pickle" => Reader {
            name: "pickle",
            seeds: vec![fixture("weights/vgg16_r32_torchvision.pth"), fixture("weights/vgg16_r32_checkpoint_f16.pt"), fixture("weights/vgg19_r32_legacy.pth")],
            structured: None,
            fixup: None,
            run: via_file("w.pth", weights_import),
        },
        "style" => Reader {
            name: "style",
            seeds: image_seeds(),
            structured: None,
            fixup: None,
            run: Box::new(|b| surftex::bounded_image::decode_bytes(b, Path::new("style.png"), &Limits::DEFAULT).map(|_| ())),
        },
        other => panic!("no reader {other}"),
    }
}

fn ci_cases() -> usize {
    std::env::var("SURFTEX_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000)
}

macro_rules! ci_fuzz {
    ($($test:ident => $name:literal),* $(,)?) => {$(
        #[test]
        fn $test() {
            let (n, ok, refused) = fuzz(&reader($name), ci_cases(), None, 1);
            assert_eq!(n, ok + refused);
            assert!(refused > 0, "{} refused nothing: the mutations do not reach it", $name);
        }
    )*};
}

ci_fuzz! {
    fuzz_obj => "obj",
    fuzz_gltf_mesh_loader => "gltf",
    fuzz_gltf_render => "render",
    fuzz_tables_raw => "tables_raw",
    fuzz_tables_resealed => "tables",
    fuzz_weights_safetensors => "safetensors",
    fuzz_weights_onnx => "onnx",
    fuzz_weights_pickle => "pickle",
    fuzz_style_images => "style",
}

/// `make fuzz`: one reader for `SURFTEX_FUZZ_SECONDS`, from a time-based seed.
#[test]
#[ignore]
fn fuzz_for_seconds() {
    let name = std::env::var("SURFTEX_FUZZ_READER").expect("SURFTEX_FUZZ_READER");
    let secs: f64 = std::env::var("SURFTEX_FUZZ_SECONDS").ok().and_then(|v| v.parse().ok()).unwrap_or(60.0);
    let seed = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(7);
    let (n, ok, refused) = fuzz(&reader(&name), usize::MAX, Some(Instant::now() + Duration::from_secs_f64(secs)), seed);
    println!("{{\"reader\":\"{name}\",\"inputs\":{n},\"read\":{ok},\"refused\":{refused},\"seconds\":{secs},\"seed\":{seed}}}");
}
