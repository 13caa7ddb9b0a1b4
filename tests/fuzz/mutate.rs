//! Seeded mutations of an MCAP file: bit flips, truncation, spliced and zeroed ranges, a
//! record's length rewritten, and a chunk's content mutated and packed again (zstd or none,
//! with its CRC and sizes made to match, so the reader meets the damage inside the chunk).

/// xorshift64*: tiny, seeded, deterministic.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1))
    }

    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in `0..n` (0 for n = 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }

    /// A length read from a hostile file: small, near the truth, a power of two, or anything.
    fn length(&mut self, truth: u64) -> u64 {
        match self.below(5) {
            0 => self.next(),
            1 => truth.wrapping_add(1 + self.below(64) as u64),
            2 => truth ^ (1 << self.below(64)),
            3 => 1 << self.below(64),
            _ => u64::MAX - self.below(16) as u64,
        }
    }
}

/// How a mutant was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    Flip,
    Truncate,
    Splice,
    Zero,
    Length,
    Chunk,
}

/// The number of kinds.
pub const KINDS: usize = 6;

pub struct Mutant {
    pub seed: String,
    pub kind: Kind,
    /// The generator's state before it was made: with the seed file it names the mutant.
    pub state: u64,
    pub bytes: Vec<u8>,
}

impl Mutant {
    pub fn name(&self) -> String {
        let seed = self.seed.trim_end_matches(".mcap");
        format!("{seed}-{:?}-{:016x}", self.kind, self.state).to_lowercase()
    }

    pub fn make(seed_name: &str, seed: &[u8], rng: &mut Rng) -> Mutant {
        let state = rng.0;
        let kind = match rng.below(KINDS) {
            0 => Kind::Flip,
            1 => Kind::Truncate,
            2 => Kind::Splice,
            3 => Kind::Zero,
            4 => Kind::Length,
            _ => Kind::Chunk,
        };
        let mut b = seed.to_vec();
        match kind {
            Kind::Flip => flip(&mut b, rng),
            Kind::Truncate => b.truncate(rng.below(b.len())),
            Kind::Splice => splice(&mut b, rng),
            Kind::Zero => {
                let at = rng.below(b.len());
                let n = 1 + rng.below(4096.min(b.len() - at));
                b[at..at + n].fill(0);
            }
            Kind::Length => length(&mut b, rng),
            Kind::Chunk => chunk(&mut b, rng),
        }
        Mutant {
            seed: seed_name.to_string(),
            kind,
            state,
            bytes: b,
        }
    }
}

fn flip(b: &mut [u8], rng: &mut Rng) {
    for _ in 0..1 + rng.below(8) {
        let at = rng.below(b.len());
        b[at] ^= 1 << rng.below(8);
    }
}

/// A range of the file copied over another place, or inserted there.
fn splice(b: &mut Vec<u8>, rng: &mut Rng) {
    let from = rng.below(b.len());
    let n = 1 + rng.below(4096.min(b.len() - from));
    let piece = b[from..from + n].to_vec();
    let to = rng.below(b.len());
    if rng.below(2) == 0 {
        b.splice(to..to, piece);
    } else {
        let end = (to + n).min(b.len());
        b[to..end].copy_from_slice(&piece[..end - to]);
    }
}

/// The top-level records: (offset, opcode, body length).
pub fn records(b: &[u8]) -> Vec<(usize, u8, u64)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= b.len() {
        let len = u64::from_le_bytes(b[pos + 1..pos + 9].try_into().unwrap());
        out.push((pos, b[pos], len));
        match (pos + 9).checked_add(len as usize) {
            Some(end) if end <= b.len() => pos = end,
            _ => break,
        }
    }
    out
}

/// A record's length, or a length field of a chunk's header, rewritten.
fn length(b: &mut [u8], rng: &mut Rng) {
    let recs = records(b);
    let (pos, op, len) = recs[rng.below(recs.len())];
    let body = pos + 9;
    // chunk: uncompressed size at 16, compression length at 28 (u32), records length at 32 + c
    let field = if op == 0x06 && rng.below(2) == 0 && body + 40 <= b.len() {
        let c = u32::from_le_bytes(b[body + 28..body + 32].try_into().unwrap()) as usize;
        match rng.below(3) {
            0 => body + 16,
            1 => {
                let v = rng.next() as u32;
                b[body + 28..body + 32].copy_from_slice(&v.to_le_bytes());
                return;
            }
            _ if body + 40 + c <= b.len() => body + 32 + c,
            _ => body + 16,
        }
    } else {
        pos + 1
    };
    let old = u64::from_le_bytes(b[field..field + 8].try_into().unwrap());
    let new = rng.length(if field == pos + 1 { len } else { old });
    b[field..field + 8].copy_from_slice(&new.to_le_bytes());
}

/// One chunk unpacked, its records mutated (a length rewritten, bits flipped, a range zeroed)
/// and packed again, zstd or uncompressed, with its sizes and (mostly) its CRC made to match.
fn chunk(b: &mut Vec<u8>, rng: &mut Rng) {
    let chunks: Vec<(usize, u8, u64)> = records(b).into_iter().filter(|r| r.1 == 0x06).collect();
    if chunks.is_empty() {
        return flip(b, rng);
    }
    let (pos, _, len) = chunks[rng.below(chunks.len())];
    let body = &b[pos + 9..pos + 9 + len as usize];
    let c = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
    let compression = &body[32..32 + c];
    let data = &body[40 + c..];
    let mut inner = if compression == b"zstd" {
        match zstd::decode_all(data) {
            Ok(d) => d,
            Err(_) => return flip(b, rng),
        }
    } else {
        data.to_vec()
    };
    let times = body[..16].to_vec();
    if inner.is_empty() {
        return flip(b, rng);
    }
    // the records inside: opcode, length, body
    let mut heads = Vec::new();
    let mut p = 0;
    while p + 9 <= inner.len() {
        heads.push(p);
        let l = u64::from_le_bytes(inner[p + 1..p + 9].try_into().unwrap());
        match usize::try_from(l).ok().and_then(|l| (p + 9).checked_add(l)) {
            Some(next) => p = next,
            None => break,
        }
    }
    match rng.below(3) {
        0 if !heads.is_empty() => {
            let h = heads[rng.below(heads.len())];
            let old = u64::from_le_bytes(inner[h + 1..h + 9].try_into().unwrap());
            let new = rng.length(old);
            inner[h + 1..h + 9].copy_from_slice(&new.to_le_bytes());
        }
        1 => flip(&mut inner, rng),
        _ => {
            let at = rng.below(inner.len());
            let n = 1 + rng.below(256.min(inner.len() - at));
            inner[at..at + n].fill(0);
        }
    }
    let zstd = rng.below(2) == 0;
    let packed = if zstd {
        zstd::encode_all(&inner[..], 1).unwrap()
    } else {
        inner.clone()
    };
    let crc = if rng.below(4) == 0 { 0 } else { crc32(&inner) };
    let name: &[u8] = if zstd { b"zstd" } else { b"" };
    let mut uncompressed = inner.len() as u64;
    if rng.below(6) == 0 {
        uncompressed = rng.length(uncompressed);
    }
    let mut rec = times;
    rec.extend(uncompressed.to_le_bytes());
    rec.extend(crc.to_le_bytes());
    rec.extend((name.len() as u32).to_le_bytes());
    rec.extend(name);
    rec.extend((packed.len() as u64).to_le_bytes());
    rec.extend(&packed);
    let mut record = vec![0x06];
    record.extend((rec.len() as u64).to_le_bytes());
    record.extend(rec);
    b.splice(pos..pos + 9 + len as usize, record);
}

/// CRC-32 (IEEE), as MCAP uses it.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in data {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xedb8_8320 & (!(crc & 1)).wrapping_add(1));
        }
    }
    !crc
}
