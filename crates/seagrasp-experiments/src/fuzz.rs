//! Structure-aware mutation fuzzing of seagrasp's file readers (no coverage guidance: the
//! stable toolchain has no `cargo fuzz`). A [`Mutator`] derives inputs from valid seed files —
//! byte flips and interesting bytes, deletions, duplications and truncations of chunks, and for
//! text the replacement of numeric tokens by extreme ones (`1e308`, `-1`, `nan`, huge counts)
//! and the deletion or duplication of lines — and [`run_campaign`] feeds them to a reader,
//! catching panics and timing every call. Seeded: the same seed gives the same inputs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

/// Numbers a mutated text file gets in place of one of its own.
const INTERESTING_NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-0",
    "4294967296",
    "1000000000000",
    "18446744073709551615",
    "99999999999999999999999",
    "0.000000000000000000001",
    "3",
    "",
];

/// Bytes a mutated file gets in place of one of its own.
const INTERESTING_BYTES: &[u8] = &[0, 0xff, 0x7f, 0x80, b'\n', b'-', b'9', b'"', b'[', b'='];

/// Seeded mutations of seed inputs.
#[derive(Debug, Clone)]
pub struct Mutator {
    rng: ChaCha8Rng,
}

impl Mutator {
    /// A mutator drawing from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One to four stacked mutations of `input`.
    pub fn mutate(&mut self, input: &[u8]) -> Vec<u8> {
        let mut out = input.to_vec();
        let n = self.rng.random_range(1..=4);
        for _ in 0..n {
            self.mutate_once(&mut out);
        }
        out
    }

    fn mutate_once(&mut self, b: &mut Vec<u8>) {
        let len = b.len();
        let at = |rng: &mut ChaCha8Rng| {
            if len == 0 {
                0
            } else {
                rng.random_range(0..len)
            }
        };
        match self.rng.random_range(0..9) {
            // Flip a bit.
            0 if len > 0 => {
                let i = at(&mut self.rng);
                b[i] ^= 1 << self.rng.random_range(0..8);
            }
            // An interesting byte.
            1 if len > 0 => {
                let i = at(&mut self.rng);
                b[i] = INTERESTING_BYTES[self.rng.random_range(0..INTERESTING_BYTES.len())];
            }
            // Delete a chunk.
            2 if len > 0 => {
                let i = at(&mut self.rng);
                let k = self.rng.random_range(1..=16.min(len - i));
                b.drain(i..i + k);
            }
            // Duplicate a chunk.
            3 if len > 0 => {
                let i = at(&mut self.rng);
                let k = self.rng.random_range(1..=64.min(len - i));
                let chunk: Vec<u8> = b[i..i + k].to_vec();
                let j = self.rng.random_range(0..=b.len());
                b.splice(j..j, chunk);
            }
            // Truncate.
            4 if len > 0 => {
                let i = at(&mut self.rng);
                b.truncate(i);
            }
            // Replace a numeric token (text).
            5 | 6 => {
                let tokens = numeric_tokens(b);
                if tokens.is_empty() {
                    return;
                }
                let (s, e) = tokens[self.rng.random_range(0..tokens.len())];
                let with = INTERESTING_NUMBERS[self.rng.random_range(0..INTERESTING_NUMBERS.len())];
                b.splice(s..e, with.bytes());
            }
            // Delete or duplicate a line (text).
            7 => {
                let lines = line_spans(b);
                if lines.is_empty() {
                    return;
                }
                let (s, e) = lines[self.rng.random_range(0..lines.len())];
                if self.rng.random_bool(0.5) {
                    b.drain(s..e);
                } else {
                    let line: Vec<u8> = b[s..e].to_vec();
                    b.splice(e..e, line);
                }
            }
            // Random bytes appended.
            _ => {
                let k = self.rng.random_range(1..32);
                for _ in 0..k {
                    b.push(self.rng.random());
                }
            }
        }
    }
}

/// Byte ranges of the numbers in `b` (runs of digits, signs, dots and exponents).
fn numeric_tokens(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && b[s - 1] == b'-' {
                s -= 1;
            }
            let mut e = i;
            while e < b.len()
                && (b[e].is_ascii_digit() || matches!(b[e], b'.' | b'e' | b'E' | b'-' | b'+'))
            {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

/// Byte ranges of the lines of `b`, each with its newline.
fn line_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < b.len() {
        out.push((s, b.len()));
    }
    out
}

/// What a campaign found.
#[derive(Debug, Clone, Default)]
pub struct Campaign {
    /// The reader's name.
    pub reader: String,
    /// Inputs tried (the seeds themselves included).
    pub inputs: usize,
    /// Inputs the reader accepted.
    pub accepted: usize,
    /// Inputs the reader refused with an error.
    pub refused: usize,
    /// Inputs on which the reader panicked (kept whole, to become regression tests).
    pub crashers: Vec<Vec<u8>>,
    /// Total time in the reader, seconds.
    pub seconds: f64,
    /// The slowest single input, seconds.
    pub slowest_s: f64,
    /// An example refusal message (the first), to show what users see.
    pub example_error: Option<String>,
}

/// Feeds the `seeds` and `inputs` mutations of them to `reader` (`Ok` for an accepted input,
/// `Err(message)` for a refusal), catching panics. Every input comes from `seed`.
pub fn run_campaign(
    reader_name: &str,
    seeds: &[Vec<u8>],
    inputs: usize,
    seed: u64,
    mut reader: impl FnMut(&[u8]) -> Result<(), String>,
) -> Campaign {
    let mut c = Campaign {
        reader: reader_name.to_string(),
        ..Campaign::default()
    };
    if seeds.is_empty() {
        return c;
    }
    let mut m = Mutator::new(seed);
    let mut pick = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
    for k in 0..seeds.len() + inputs {
        let input = match seeds.get(k) {
            Some(s) => s.clone(),
            None => m.mutate(&seeds[pick.random_range(0..seeds.len())]),
        };
        let t = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| reader(&input)));
        let dt = t.elapsed().as_secs_f64();
        c.seconds += dt;
        c.slowest_s = c.slowest_s.max(dt);
        c.inputs += 1;
        match r {
            Ok(Ok(())) => c.accepted += 1,
            Ok(Err(e)) => {
                c.refused += 1;
                if c.example_error.is_none() {
                    c.example_error = Some(e);
                }
            }
            Err(_) => c.crashers.push(input),
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_seeded_and_change_the_input() {
        let seed = b"res 0.05\nsize 12\ndata\n".to_vec();
        let a: Vec<Vec<u8>> = {
            let mut m = Mutator::new(3);
            (0..50).map(|_| m.mutate(&seed)).collect()
        };
        let b: Vec<Vec<u8>> = {
            let mut m = Mutator::new(3);
            (0..50).map(|_| m.mutate(&seed)).collect()
        };
        assert_eq!(a, b);
        assert!(a.iter().filter(|x| **x != seed).count() > 40);
        assert_eq!(numeric_tokens(b"a -1.5e3 b 7"), vec![(2, 8), (11, 12)]);
        assert_eq!(line_spans(b"a\nbc"), vec![(0, 2), (2, 4)]);
    }

    #[test]
    fn a_campaign_counts_refusals_and_catches_panics() {
        let seeds = vec![b"12".to_vec()];
        let c = run_campaign("toy", &seeds, 200, 1, |b| {
            let s = std::str::from_utf8(b).map_err(|e| e.to_string())?;
            let n: u64 = s
                .trim()
                .parse()
                .map_err(|_| format!("not a count: {s:?}"))?;
            // A reader with a bug: it indexes by the count.
            let v = [0u8; 100];
            let _ = v[usize::try_from(n).unwrap_or(usize::MAX).min(1000)];
            Ok(())
        });
        assert_eq!(c.inputs, 201);
        assert_eq!(c.accepted + c.refused + c.crashers.len(), c.inputs);
        assert!(c.accepted >= 1 && c.refused > 0);
        // "1000000000000", "4294967296", "99…", "3" … some counts ≥ 100 panic.
        assert!(!c.crashers.is_empty());
    }
}
