//! Keeps collision graphs on disk between runs, so that planning the same placed mesh
//! again (with other strips, field, outputs or stiffness options, which do not change
//! the graph) reads the graph instead of building it. A graph is keyed by everything
//! [`super::collide`] reads: the mesh's segments, the nozzle, the orientations, the
//! method, and the build of wireplan itself (a hash of its sources), so no other build
//! ever reads it. Knows nothing of how a graph is built or used.
//!
//! A cache file is one graph's arrays, little-endian, after a header (magic, format,
//! key, node and orientation counts) and before a checksum of everything else. A file
//! that is short, fails its checksum or does not fit the mesh is set aside with a note
//! and the graph is built again; a cache that cannot be written only costs the speed.
//! Files are written under a temporary name and renamed, so a reader never sees half a
//! file (one left by a run killed while writing goes an hour later); the folder is kept
//! under its size limit by removing the least recently used.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::SystemTime;

use super::{CollideStats, CollisionGraph, Method};
use crate::mesh::WireMesh;
use crate::printer::{Orientations, Printer};

/// The file format's version (part of the header; a change makes older files misses).
const FORMAT: u32 = 1;
const MAGIC: &[u8; 8] = b"WPGRAPH\0";
/// Bytes of the header: the magic, the format, then the key's two words and the node,
/// orientation and word counts (`u64` each).
const HEADER: usize = 8 + 4 + 5 * 8;
/// Extension of cache files; nothing else in the folder is read or removed.
const EXTENSION: &str = "wpgraph";
/// Hash of the sources this build was made from (`build.rs`).
const SOURCE_HASH: &str = env!("WIREPLAN_SOURCE_HASH");

/// A folder of collision graphs from earlier runs, and what happened to them in this one.
#[derive(Debug)]
pub struct GraphCache {
    dir: PathBuf,
    max_bytes: u64,
    notes: Mutex<Vec<String>>,
}

/// What a cache lookup keys on: two 64-bit hashes of the graph's inputs, from different seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Key([u64; 2]);

impl GraphCache {
    /// A cache in `dir` (made when first written) holding at most `max_bytes` of graphs.
    pub fn new(dir: impl Into<PathBuf>, max_bytes: u64) -> GraphCache {
        GraphCache { dir: dir.into(), max_bytes, notes: Mutex::new(Vec::new()) }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What the cache did so far, a line each (read, written, set aside, not written and
    /// why), for the caller to show.
    pub fn notes(&self) -> Vec<String> {
        self.notes.lock().map(|n| n.clone()).unwrap_or_default()
    }

    fn note(&self, line: String) {
        if let Ok(mut n) = self.notes.lock() {
            n.push(line);
        }
    }

    fn path(&self, key: &Key) -> PathBuf {
        self.dir.join(format!("{:016x}{:016x}.{EXTENSION}", key.0[0], key.0[1]))
    }

    /// The key of the graph [`super::collide`] would build from these inputs.
    pub(super) fn key(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, method: Method) -> Key {
        let mut h = [WordHash::new(0x243f_6a88_85a3_08d3), WordHash::new(0x1319_8a2e_0370_7344)];
        let mut word = |w: u64| h.iter_mut().for_each(|h| h.word(w));
        for b in SOURCE_HASH.bytes().chain(format!("{method:?}").bytes()) {
            word(b as u64);
        }
        // The nozzle as its profile writes it: every field, in a fixed order.
        let nozzle = serde_json::to_string(&printer.nozzle).unwrap_or_default();
        nozzle.bytes().for_each(|b| word(b as u64));
        word(dirs.len() as u64);
        for d in dirs.dirs() {
            [d.x, d.y, d.z].into_iter().for_each(|c| word(c.to_bits()));
        }
        word(mesh.edges().len() as u64);
        for e in 0..mesh.edges().len() {
            let (p, q) = mesh.segment(e);
            [p.x, p.y, p.z, q.x, q.y, q.z].into_iter().for_each(|c| word(c.to_bits()));
        }
        Key([h[0].finish(), h[1].finish()])
    }

    /// The graph stored under `key`, if there is one that reads whole and fits a graph of
    /// `nodes` nodes over `dirs` orientations; `None` (with a note when a file was there
    /// but unusable) otherwise.
    pub(super) fn load(&self, key: &Key, nodes: usize, dirs: usize) -> Option<CollisionGraph> {
        let path = self.path(key);
        let (len, file) = match std::fs::File::open(&path).and_then(|f| Ok((f.metadata()?.len(), f))) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
            Err(e) => {
                self.note(format!("cannot read cached graph {}: {e}; building it", path.display()));
                return None;
            }
        };
        match read_graph(std::io::BufReader::with_capacity(1 << 16, file), len, key, nodes, dirs) {
            Ok(g) => {
                // Recently used: the last to go when the folder is trimmed.
                let _ = std::fs::File::options().append(true).open(&path).and_then(|f| f.set_modified(SystemTime::now()));
                self.note(format!("collision graph read from {}", path.display()));
                Some(g)
            }
            Err(why) => {
                self.note(format!("cached graph {} is unusable ({why}); building it again", path.display()));
                let _ = std::fs::remove_file(&path);
                None
            }
        }
    }

    /// Stores `g` under `key`, then trims the folder to its limit. Failures are noted,
    /// never raised: without the cache the plan is the same, only slower next time.
    pub(super) fn store(&self, key: &Key, g: &CollisionGraph) {
        let size = file_size(g);
        if size > self.max_bytes {
            self.note(format!(
                "collision graph not cached: {:.1} MiB is over the cache's limit of {:.1} MiB",
                size as f64 / 1048576.0,
                self.max_bytes as f64 / 1048576.0
            ));
            return;
        }
        let path = self.path(key);
        let tmp = self.dir.join(format!(".{}.tmp-{}", path.file_name().and_then(|n| n.to_str()).unwrap_or("graph"), std::process::id()));
        let written = std::fs::create_dir_all(&self.dir)
            .and_then(|()| std::fs::File::create(&tmp))
            .and_then(|f| write_graph(std::io::BufWriter::with_capacity(1 << 16, f), g, key))
            .and_then(|()| std::fs::rename(&tmp, &path));
        match written {
            Ok(()) => {
                self.note(format!("collision graph cached in {}", path.display()));
                self.trim(&path);
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                self.note(format!("collision graph not cached in {}: {e}", self.dir.display()));
            }
        }
    }

    /// Removes the least recently used graphs (never `keep`) until the folder's graphs
    /// fit the limit, and the half-written files of runs killed while writing (older than
    /// [`STALE_WRITE`]).
    fn trim(&self, keep: &Path) {
        let Ok(entries) = std::fs::read_dir(&self.dir) else { return };
        let now = SystemTime::now();
        let mut files: Vec<(SystemTime, u64, PathBuf)> = Vec::new();
        for e in entries.flatten() {
            let (path, Ok(m)) = (e.path(), e.metadata()) else { continue };
            let modified = m.modified().unwrap_or(SystemTime::UNIX_EPOCH);
            if path.extension().is_some_and(|x| x == EXTENSION) {
                files.push((modified, m.len(), path));
            } else if is_partial(&path) && now.duration_since(modified).is_ok_and(|age| age > STALE_WRITE) {
                let _ = std::fs::remove_file(&path);
            }
        }
        let mut total: u64 = files.iter().map(|f| f.1).sum();
        // Oldest first; ties by name, so the order does not depend on the listing.
        files.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.2.cmp(&b.2)));
        for (_, len, path) in files {
            if total <= self.max_bytes {
                break;
            }
            if path != keep && std::fs::remove_file(&path).is_ok() {
                total -= len;
            }
        }
    }
}

/// A file being written is renamed into place within seconds: one this much older was
/// left by a run that was killed while writing it.
const STALE_WRITE: std::time::Duration = std::time::Duration::from_secs(3600);

/// Whether `path` is a cache file being written (`.KEY.wpgraph.tmp-PID`, see
/// [`GraphCache::store`]).
fn is_partial(path: &Path) -> bool {
    path.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.') && n.contains(&format!(".{EXTENSION}.tmp-")))
}

/// The bytes of `g`'s cache file but its statistics' few hundred.
fn file_size(g: &CollisionGraph) -> u64 {
    let words32 = g.out_start.len() + g.arc_target.len() + g.arc_span.len() + g.in_start.len() + g.in_arcs.len();
    let words64 = g.arc_words.len() + g.self_bits.len() + g.platform_bits.len();
    // The header, ten lengths and the checksum.
    (HEADER + 8 * 11 + 4 * words32 + g.arc_first.len() + 8 * words64) as u64
}

/// A 64-bit hash over words (FxHash's step: rotate, xor, multiply) with a final mix; for
/// cache keys and checksums against accidents, not against adversaries. Written here
/// rather than taken from a crate: std's hasher may change between Rust releases, and the
/// key must not, nor must a cache file's checksum.
struct WordHash(u64);

impl WordHash {
    const K: u64 = 0x517c_c1b7_2722_0a95;

    fn new(seed: u64) -> WordHash {
        WordHash(seed)
    }

    #[inline]
    fn word(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(WordHash::K);
    }

    fn finish(&self) -> u64 {
        // splitmix64's finaliser: every input bit reaches every output bit.
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// Checksum of `bytes`: four interleaved word hashes (independent chains, so the hash
/// runs at the speed of memory), then the tail.
fn checksum(bytes: &[u8]) -> u64 {
    let mut lanes = [WordHash::new(1), WordHash::new(2), WordHash::new(3), WordHash::new(4)];
    let mut chunks = bytes.chunks_exact(32);
    for c in &mut chunks {
        for (l, w) in lanes.iter_mut().zip(c.chunks_exact(8)) {
            l.word(u64::from_le_bytes(w.try_into().unwrap_or([0; 8])));
        }
    }
    let mut all = WordHash::new(bytes.len() as u64);
    for l in &lanes {
        all.word(l.finish());
    }
    for &b in chunks.remainder() {
        all.word(b as u64);
    }
    all.finish()
}

/// Words of a graph array, as the file holds them.
trait Word: bytemuck::Pod {
    fn to_le(self) -> Self;
}
impl Word for u8 {
    fn to_le(self) -> u8 {
        self
    }
}
impl Word for u32 {
    fn to_le(self) -> u32 {
        u32::to_le(self)
    }
}
impl Word for u64 {
    fn to_le(self) -> u64 {
        u64::to_le(self)
    }
}

/// Writes the file's pieces in order and sums them: each piece is checksummed where it
/// lies (the arrays are not copied into one buffer, whose fresh pages would cost as much
/// as the write).
struct Writer<W: Write> {
    out: W,
    sum: WordHash,
}

impl<W: Write> Writer<W> {
    fn bytes(&mut self, b: &[u8]) -> std::io::Result<()> {
        self.sum.word(checksum(b));
        self.out.write_all(b)
    }
    fn u64(&mut self, x: u64) -> std::io::Result<()> {
        self.bytes(&x.to_le_bytes())
    }
    /// The length, then the words, little-endian.
    fn array<T: Word>(&mut self, v: &[T]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        if cfg!(target_endian = "little") {
            self.bytes(bytemuck::cast_slice(v))
        } else {
            let le: Vec<T> = v.iter().map(|x| x.to_le()).collect();
            self.bytes(bytemuck::cast_slice(&le))
        }
    }
}

/// Writes `g` as a cache file: the header, the arrays, the statistics and the checksum.
fn write_graph(out: impl Write, g: &CollisionGraph, key: &Key) -> std::io::Result<()> {
    let mut w = Writer { out, sum: WordHash::new(FORMAT as u64) };
    let mut head = Vec::with_capacity(HEADER);
    head.extend_from_slice(MAGIC);
    head.extend_from_slice(&FORMAT.to_le_bytes());
    for x in [key.0[0], key.0[1], g.nodes() as u64, g.dirs as u64, g.words as u64] {
        head.extend_from_slice(&x.to_le_bytes());
    }
    w.bytes(&head)?;
    w.array(&g.out_start)?;
    w.array(&g.arc_target)?;
    w.array(&g.arc_span)?;
    w.array(&g.arc_first)?;
    w.array(&g.arc_words)?;
    w.array(&g.in_start)?;
    w.array(&g.in_arcs)?;
    w.array(&g.self_bits)?;
    w.array(&g.platform_bits)?;
    w.array(&serde_json::to_vec(&g.stats).unwrap_or_default())?;
    let sum = w.sum.finish();
    w.out.write_all(&sum.to_le_bytes())?;
    w.out.flush()
}

/// Reads a cache file's pieces in order and sums them as [`Writer`] did; `left` is what
/// the file has left to read, so that no length in a damaged file allocates more.
struct Reader<R: Read> {
    inp: R,
    left: u64,
    sum: WordHash,
}

impl<R: Read> Reader<R> {
    fn fill(&mut self, b: &mut [u8]) -> Result<(), String> {
        if (b.len() as u64) > self.left {
            return Err("file is short".to_string());
        }
        self.inp.read_exact(b).map_err(|e| format!("cannot read it: {e}"))?;
        self.left -= b.len() as u64;
        self.sum.word(checksum(b));
        Ok(())
    }
    fn u64(&mut self) -> Result<u64, String> {
        let mut b = [0; 8];
        self.fill(&mut b)?;
        Ok(u64::from_le_bytes(b))
    }
    fn array<T: Word>(&mut self) -> Result<Vec<T>, String> {
        let n = self.u64()?;
        let width = std::mem::size_of::<T>() as u64;
        if n.checked_mul(width).is_none_or(|b| b > self.left) {
            return Err("file is short".to_string());
        }
        let mut v = vec![T::zeroed(); n as usize];
        self.fill(bytemuck::cast_slice_mut(&mut v))?;
        if cfg!(target_endian = "big") {
            v.iter_mut().for_each(|x| *x = x.to_le());
        }
        Ok(v)
    }
}

/// Reads a cache file of `len` bytes written for `key`, for a graph of `nodes` nodes
/// over `dirs` orientations; why not, when it cannot be used.
fn read_graph(inp: impl Read, len: u64, key: &Key, nodes: usize, dirs: usize) -> Result<CollisionGraph, String> {
    let mut r = Reader { inp, left: len.checked_sub(8).ok_or("file is short")?, sum: WordHash::new(FORMAT as u64) };
    let mut head = [0u8; HEADER];
    r.fill(&mut head)?;
    let word = |i: usize| u64::from_le_bytes(head[12 + 8 * i..20 + 8 * i].try_into().unwrap_or([0; 8]));
    if &head[..8] != MAGIC || head[8..12] != FORMAT.to_le_bytes() {
        return Err("not a wireplan graph of this format".to_string());
    }
    if [word(0), word(1)] != key.0 {
        return Err("written for other inputs".to_string());
    }
    let (n, d, words) = (word(2), word(3), word(4));
    if n != nodes as u64 || d != dirs as u64 || words != dirs.div_ceil(64) as u64 {
        return Err(format!("a graph of {n} nodes over {d} orientations, not {nodes} over {dirs}"));
    }
    let words = words as usize;
    let out_start: Vec<u32> = r.array()?;
    let arc_target: Vec<u32> = r.array()?;
    let arc_span: Vec<u32> = r.array()?;
    let arc_first: Vec<u8> = r.array()?;
    let arc_words: Vec<u64> = r.array()?;
    let in_start: Vec<u32> = r.array()?;
    let in_arcs: Vec<u32> = r.array()?;
    let self_bits: Vec<u64> = r.array()?;
    let platform_bits: Vec<u64> = r.array()?;
    let stats_json: Vec<u8> = r.array()?;
    let mut sum = [0u8; 8];
    r.inp.read_exact(&mut sum).map_err(|_| "file is short".to_string())?;
    if r.left != 0 || r.sum.finish().to_le_bytes() != sum {
        return Err("checksum does not match".to_string());
    }
    let stats: CollideStats = serde_json::from_slice(&stats_json).map_err(|e| format!("statistics unreadable: {e}"))?;
    let arcs = arc_target.len();
    // The shapes the accessors index by, so that no later lookup can go out of bounds.
    let shaped = out_start.len() == nodes + 1
        && out_start.first() == Some(&0)
        && out_start.last().is_some_and(|&x| x as usize == arcs)
        && out_start.windows(2).all(|w| w[0] <= w[1])
        && arc_target.iter().all(|&t| (t as usize) < nodes)
        && arc_span.len() == arcs + 1
        && arc_span.first() == Some(&0)
        && arc_span.windows(2).all(|w| w[0] < w[1])
        && arc_span.last().is_some_and(|&x| x as usize == arc_words.len())
        && arc_first.len() == arcs
        && arc_first.iter().zip(arc_span.windows(2)).all(|(&f, s)| f as usize + (s[1] - s[0]) as usize <= words)
        && in_start.len() == nodes + 1
        && in_start.last().is_some_and(|&x| x as usize == arcs)
        && in_start.windows(2).all(|w| w[0] <= w[1])
        && in_arcs.len() == arcs
        && in_arcs.iter().all(|&k| (k as usize) < arcs)
        && self_bits.len() == 2 * nodes * words
        && platform_bits.len() == nodes * words;
    if !shaped {
        return Err("its arrays do not fit together".to_string());
    }
    Ok(CollisionGraph { dirs, words, out_start, arc_target, arc_span, arc_first, arc_words, in_start, in_arcs, self_bits, platform_bits, stats: CollideStats { from_cache: true, ..stats } })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, tests::grid_mesh, CollideOptions};

    fn same(a: &CollisionGraph, b: &CollisionGraph) -> bool {
        a.dirs == b.dirs
            && a.words == b.words
            && a.out_start == b.out_start
            && a.arc_target == b.arc_target
            && a.arc_span == b.arc_span
            && a.arc_first == b.arc_first
            && a.arc_words == b.arc_words
            && a.in_start == b.in_start
            && a.in_arcs == b.in_arcs
            && a.self_bits == b.self_bits
            && a.platform_bits == b.platform_bits
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("wireplan-cache-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_stored_graph_reads_back_whole_and_a_damaged_one_is_set_aside() {
        let mesh = grid_mesh(4, 3, 20.0, 2.0);
        let p = Printer::default();
        let dirs = p.orientations();
        let dir = scratch("roundtrip");
        let cache = GraphCache::new(&dir, 1 << 30);
        let opts = CollideOptions { cache: Some(&cache), ..Default::default() };
        let built = collide(&mesh, &p, &dirs, &opts).unwrap();
        assert!(!built.stats().from_cache);
        assert!(cache.notes().iter().any(|n| n.contains("cached in")), "{:?}", cache.notes());
        let read = collide(&mesh, &p, &dirs, &opts).unwrap();
        assert!(read.stats().from_cache);
        assert!(same(&built, &read));
        assert_eq!(read.stats().arcs, built.stats().arcs);

        // Every single flipped byte is caught, by the checksum or the header.
        let key = GraphCache::key(&mesh, &p, &dirs, Method::Exact);
        let path = cache.path(&key);
        let good = std::fs::read(&path).unwrap();
        let stats_len = serde_json::to_vec(built.stats()).unwrap().len() as u64;
        assert_eq!(good.len() as u64, file_size(&built) + stats_len);
        let n = mesh.edges().len();
        let read = |b: &[u8], key: &Key, n: usize| read_graph(b, b.len() as u64, key, n, dirs.len());
        assert!(read(&good, &key, n).is_ok_and(|g| same(&g, &built)));
        for at in [0, 9, 20, 60, 70, good.len() / 2, good.len() - 9, good.len() - 1] {
            let mut bad = good.clone();
            bad[at] ^= 0x10;
            assert!(read(&bad, &key, n).is_err(), "byte {at}");
        }
        assert!(read(&good[..good.len() - 3], &key, n).is_err());
        assert!(read(&good, &key, n + 1).is_err());
        assert!(read(&good, &Key([key.0[0], key.0[1] ^ 1]), n).is_err());
        // A length made huge is refused before anything that size is allocated.
        let mut huge = good.clone();
        huge[HEADER..HEADER + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert_eq!(read(&huge, &key, n).err().as_deref(), Some("file is short"));

        // A damaged file on disk: noted, removed, the graph built again and re-cached.
        let mut bad = good.clone();
        bad[good.len() / 3] ^= 1;
        std::fs::write(&path, &bad).unwrap();
        let again = collide(&mesh, &p, &dirs, &opts).unwrap();
        assert!(!again.stats().from_cache && same(&again, &built));
        assert!(cache.notes().iter().any(|n| n.contains("unusable (checksum")), "{:?}", cache.notes());
        let rewritten = std::fs::read(&path).unwrap();
        assert!(read(&rewritten, &key, n).is_ok_and(|g| same(&g, &built)));
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Random damage (flipped bits, bytes overwritten, the file cut short or grown) is
    /// refused, never a panic and never a different graph.
    #[test]
    fn random_damage_is_refused() {
        let mesh = grid_mesh(3, 2, 20.0, 2.0);
        let p = Printer::default();
        let dirs = p.orientations();
        let g = collide(&mesh, &p, &dirs, &CollideOptions::default()).unwrap();
        let key = GraphCache::key(&mesh, &p, &dirs, Method::Exact);
        let mut good = Vec::new();
        write_graph(&mut good, &g, &key).unwrap();
        let n = mesh.edges().len();
        let mut rng = crate::testutil::Lcg::new(17);
        for case in 0..400 {
            let mut bad = good.clone();
            let at = (rng.next_u64() % bad.len() as u64) as usize;
            match case % 4 {
                0 => bad[at] ^= 1 << (rng.next_u64() % 8),
                1 => bad[at..(at + 8).min(good.len())].iter_mut().for_each(|b| *b = rng.next_u64() as u8),
                2 => bad.truncate(at),
                _ => bad.extend((0..1 + at % 9).map(|i| i as u8)),
            }
            if bad == good {
                continue;
            }
            assert!(read_graph(&bad[..], bad.len() as u64, &key, n, dirs.len()).is_err(), "case {case} at {at}");
        }
    }

    #[test]
    fn the_key_follows_every_input_the_graph_is_built_from() {
        let mesh = grid_mesh(3, 3, 20.0, 2.0);
        let p = Printer::default();
        let dirs = p.orientations();
        let k = GraphCache::key(&mesh, &p, &dirs, Method::Exact);
        assert_eq!(k, GraphCache::key(&mesh, &p, &dirs, Method::Exact));
        assert_ne!(k, GraphCache::key(&grid_mesh(3, 3, 20.0, 2.5), &p, &dirs, Method::Exact));
        assert_ne!(k, GraphCache::key(&mesh, &p, &dirs, Method::Sampled { samples: 3 }));
        let mut wider = p.clone();
        wider.nozzle.head_radius_mm += 0.01;
        assert_ne!(k, GraphCache::key(&mesh, &wider, &dirs, Method::Exact));
        assert_ne!(k, GraphCache::key(&mesh, &p, &Orientations::new(200, 90.0), Method::Exact));
    }

    #[test]
    fn the_folder_keeps_under_its_limit_dropping_the_least_recently_used() {
        let p = Printer::default();
        let dirs = p.orientations();
        let meshes: Vec<WireMesh> = (0..3).map(|i| grid_mesh(3, 3, 20.0, 1.0 + i as f64)).collect();
        let sizes: Vec<u64> = meshes
            .iter()
            .map(|m| {
                let mut bytes = Vec::new();
                write_graph(&mut bytes, &collide(m, &p, &dirs, &CollideOptions::default()).unwrap(), &GraphCache::key(m, &p, &dirs, Method::Exact)).unwrap();
                bytes.len() as u64
            })
            .collect();
        let dir = scratch("trim");
        // Room for any two, not for all three (with room for the statistics' timings to
        // print a few digits longer or shorter).
        let cache = GraphCache::new(&dir, sizes.iter().sum::<u64>() - sizes.iter().min().unwrap() / 2);
        let opts = CollideOptions { cache: Some(&cache), ..Default::default() };
        let path = |m: &WireMesh| cache.path(&GraphCache::key(m, &p, &dirs, Method::Exact));
        collide(&meshes[0], &p, &dirs, &opts).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        collide(&meshes[1], &p, &dirs, &opts).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        // Reading mesh 0's graph makes mesh 1's the least recently used.
        assert!(collide(&meshes[0], &p, &dirs, &opts).unwrap().stats().from_cache);
        std::thread::sleep(std::time::Duration::from_millis(20));
        collide(&meshes[2], &p, &dirs, &opts).unwrap();
        assert!(path(&meshes[0]).exists() && path(&meshes[2]).exists());
        assert!(!path(&meshes[1]).exists());

        // A half-written file of a killed run goes once it is old, not while it may be
        // another run's write in progress; other files are never touched.
        let stale = dir.join(format!(".{}.tmp-1", path(&meshes[0]).file_name().unwrap().to_str().unwrap()));
        let fresh = dir.join(".0123.wpgraph.tmp-2");
        let other = dir.join("notes.txt");
        for f in [&stale, &fresh, &other] {
            std::fs::write(f, b"partial").unwrap();
        }
        let old = SystemTime::now() - 2 * STALE_WRITE;
        std::fs::File::options().append(true).open(&stale).unwrap().set_modified(old).unwrap();
        std::fs::File::options().append(true).open(&other).unwrap().set_modified(old).unwrap();
        collide(&meshes[1], &p, &dirs, &opts).unwrap();
        assert!(!stale.exists() && fresh.exists() && other.exists());

        // A graph over the limit is not written at all, and says so.
        let tiny = GraphCache::new(scratch("tiny"), 100);
        collide(&meshes[0], &p, &dirs, &CollideOptions { cache: Some(&tiny), ..Default::default() }).unwrap();
        assert!(tiny.notes().iter().any(|n| n.contains("over the cache's limit")));
        assert!(!tiny.dir().exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
