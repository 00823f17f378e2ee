//! Test support shared by the crates' tests (a dev-dependency only): the seeded mutator of the
//! stable-toolchain mutation loops over every parser of outside bytes, so each crate's
//! `parsers_never_panic` test is only its seeds, tokens and checks.

/// A seeded xorshift mutator: byte flips, overwrites, deletions, insertions of `tokens`,
/// duplicated and cut spans, like libFuzzer's simplest mutations (the long runs are
/// `scripts/fuzz_long.sh`).
pub struct Mutator(pub u64);

impl Mutator {
    /// The next pseudo-random number.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A number below `n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// A damaged copy of `seed`: one to five mutations, insertions drawn from `tokens`.
    pub fn mutate(&mut self, seed: &[u8], tokens: &[&[u8]]) -> Vec<u8> {
        let mut b = seed.to_vec();
        for _ in 0..=self.below(4) {
            let at = self.below(b.len() + 1);
            match self.below(6) {
                0 if at < b.len() => b[at] ^= 1 << self.below(8),
                1 if at < b.len() => b[at] = self.next_u64() as u8,
                2 => {
                    let end = (at + self.below(16)).min(b.len());
                    b.drain(at..end);
                }
                3 => {
                    let t = tokens[self.below(tokens.len())];
                    b.splice(at..at, t.iter().copied());
                }
                4 if at < b.len() => {
                    let end = (at + self.below(64)).min(b.len());
                    let span = b[at..end].to_vec();
                    b.splice(at..at, span);
                }
                _ => b.truncate(at),
            }
        }
        b
    }
}
