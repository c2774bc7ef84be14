//! Fuzzing the loaders: arbitrary bytes, and mutations of valid OBJ and GLB files, must give
//! a mesh or an input error, never a panic (a panic inside a parser is caught and reported as
//! an input error too, so we also check no input reaches that path).
//!
//! Each run tries 50,000 inputs (10,000 cases per property; the glTF one tries two per case);
//! `SURFTEX_FUZZ_CASES=N` sets the cases per property for a longer run.

use proptest::prelude::*;
use std::path::Path;
use surftex::mesh::{self, export, Format};

fn cases() -> u32 {
    std::env::var("SURFTEX_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000)
}

fn check(bytes: &[u8], format: Format) {
    match mesh::parse_bytes(bytes, Path::new("fuzz"), format, None) {
        Ok((m, r)) => {
            assert!(!m.triangles.is_empty());
            assert_eq!(r.faces, m.triangles.len());
            assert!(m.positions.iter().all(|p| p.is_finite()));
            let n = m.positions.len() as u32;
            assert!(m.triangles.iter().all(|t| t.iter().all(|&i| i < n)));
            if m.has_uvs() {
                let nu = m.uvs.len() as u32;
                assert!(m.uv_triangles.iter().all(|t| t.iter().all(|&i| i < nu)));
            }
            let _ = m.topology();
        }
        Err(e) => {
            assert_eq!(e.exit_code(), 2, "{e}");
            assert!(!e.to_string().contains("parser gave up"), "a parser panicked: {e}");
        }
    }
}

fn seed_obj() -> Vec<u8> {
    b"# seed\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n\
      o quad\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf -1 -2 -3\ng other\nf 1//1 3//1 4//1\n"
        .to_vec()
}

fn seed_glb() -> Vec<u8> {
    let m = mesh::parse_bytes(&seed_obj(), Path::new("s.obj"), Format::Obj, None).unwrap().0;
    export::glb_bytes(&m, None).unwrap()
}

fn mutate(seed: &[u8], edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for &(pos, kind, val) in edits {
        if b.is_empty() {
            b.push(val);
            continue;
        }
        let i = pos % b.len();
        match kind % 4 {
            0 => b[i] = val,
            1 => b.insert(i, val),
            2 => {
                b.remove(i);
            }
            _ => b.truncate(i),
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn arbitrary_bytes_as_obj(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check(&bytes, Format::Obj);
    }

    #[test]
    fn arbitrary_bytes_as_gltf(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check(&bytes, Format::Gltf);
        // Also behind a valid GLB header, so the parser gets past the magic.
        let mut glb = b"glTF\x02\0\0\0".to_vec();
        glb.extend(((bytes.len() + 12) as u32).to_le_bytes());
        glb.extend(&bytes);
        check(&glb, Format::Gltf);
    }

    #[test]
    fn mutated_obj(edits in prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8)) {
        check(&mutate(&seed_obj(), &edits), Format::Obj);
    }

    #[test]
    fn mutated_glb(edits in prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8)) {
        check(&mutate(&seed_glb(), &edits), Format::Gltf);
    }
}

#[test]
fn obj_text_tokens() {
    // Hand-picked hostile lines.
    for text in [
        "f 1 2 3\n",
        "v 1 2\nf 1 1 1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 4 5 6 7\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 -5 -6\n",
        "v 1e309 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt nan 0\nf 1/1 2/1 3/1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/99 2/99 3/99\n",
        "mtllib /etc/passwd\nusemtl x\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1/1 2/2 3/3\nvt 0 0\nvt 1 1\n",
    ] {
        check(text.as_bytes(), Format::Obj);
    }
}
