//! The one pseudo-random generator of the tests: Marsaglia's xorshift64
//! (G. Marsaglia, "Xorshift RNGs", J. Stat. Softw. 8 (14), 2003) with the
//! shift triple (13, 7, 17), one of the triples the paper lists for a full
//! period: from any nonzero seed the state runs through every nonzero
//! 64-bit value once, a period of 2^64 - 1, before it repeats.
//!
//! Seed rule: any nonzero `u64`; each test names its seed, so its draws
//! are fixed and reproducible on every machine (no clock, no entropy).
//! Zero is refused: it is the one fixed point (a zero state stays zero).
//!
//! A draw in [0, 1) takes the state's top 53 bits over 2^53: every value a
//! multiple of 2^-53, exactly representable, 1 never reached. Not for
//! statistics that need more than a fixed, well-spread command sequence.

/// A xorshift64 (13, 7, 17) state; see the module docs.
pub struct Xorshift64(u64);

impl Xorshift64 {
    /// The generator seeded with `seed` (nonzero, see the module docs).
    pub fn new(seed: u64) -> Xorshift64 {
        assert_ne!(seed, 0, "xorshift64 needs a nonzero seed");
        Xorshift64(seed)
    }

    /// The next state.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// The next draw, uniform in [0, 1) on the multiples of 2^-53.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}
