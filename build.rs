//! Embeds `WIREPLAN_SOURCE_HASH`, a hash of the library's sources (not the binary's
//! `main.rs` and `cli/`, which build no graph), `Cargo.toml` and `Cargo.lock`: the
//! collision-graph cache keys on it, so a graph cached by one build is never read by
//! another whose code might build it differently.

use std::path::{Path, PathBuf};

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let mut files = vec![root.join("Cargo.toml"), root.join("Cargo.lock")];
    collect(&root.join("src"), &mut files);
    files.retain(|f| library(&root, f));
    files.sort();
    // FNV-1a over each file's path (relative to the crate) and contents.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap_or(f);
        eat(rel.to_string_lossy().as_bytes());
        eat(&std::fs::read(f).unwrap_or_default());
    }
    println!("cargo:rustc-env=WIREPLAN_SOURCE_HASH={h:016x}");
    // The library's files and folders one by one, so that editing the binary does not
    // rebuild the library (a new file in `src/` itself shows in `lib.rs`).
    if let Ok(entries) = std::fs::read_dir(root.join("src")) {
        for e in entries.flatten() {
            let p = e.path();
            if !library(&root, &p) {
                continue;
            }
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=Cargo.lock");
}

/// Whether `path` (under `src/`) is part of the library rather than the binary.
fn library(root: &Path, path: &Path) -> bool {
    !path.starts_with(root.join("src/main.rs")) && !path.starts_with(root.join("src/cli"))
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs" || x == "toml" || x == "json") {
            out.push(p);
        }
    }
}
