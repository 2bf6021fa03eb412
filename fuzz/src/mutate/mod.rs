//! The generator of inputs: a valid input of a decoder's corpus, then a few stacked mutations,
//! each either aware of the input's format (JSON, TOML, CSV or MCAP), blind to it (bytes), or a
//! splice of two inputs. Everything is drawn from one [`Rng`], so an input is a pure function of
//! the corpus and the generator's seed.

mod bytes;
mod csv;
mod json;
mod mcap;
mod toml;

use lifelong::rng::Rng;

/// The format of a decoder's input, which chooses the structure-aware mutations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// A JSON document (a message, a checkpoint).
    Json,
    /// A TOML file (settings, signals, scenario).
    Toml,
    /// A CSV log.
    Csv,
    /// An MCAP recording.
    Mcap,
}

/// Largest input generated [bytes]: past it a mutation is undone, so that stacked inserts do not
/// make inputs grow without end (each decoder refuses a payload past its own limit anyway,
/// which a few inputs at the limit exercise).
const MAX_INPUT_BYTES: usize = 4 << 20;

/// Share of inputs left valid, unmutated: the accepting paths and their invariants stay
/// exercised, and the decoder is seen to accept.
const UNMUTATED: f64 = 0.02;

/// Makes inputs from a corpus of valid ones.
#[derive(Debug, Clone)]
pub struct Mutator {
    corpus: Vec<Vec<u8>>,
    format: Format,
}

impl Mutator {
    /// A mutator of `corpus` (at least one input), whose inputs are all in `format`.
    ///
    /// # Panics
    /// If `corpus` is empty: a decoder without a valid input is not fuzzed structure-aware.
    pub fn new(corpus: Vec<Vec<u8>>, format: Format) -> Self {
        assert!(!corpus.is_empty(), "a corpus needs one valid input at least");
        Self { corpus, format }
    }

    /// The valid inputs.
    pub fn corpus(&self) -> &[Vec<u8>] {
        &self.corpus
    }

    /// One input: a corpus entry, most often mutated one to four times.
    pub fn input(&self, rng: &mut Rng) -> Vec<u8> {
        let mut data = pick(rng, &self.corpus).clone();
        if rng.uniform() < UNMUTATED {
            return data;
        }
        // Mostly one or two mutations: an input close to a valid one reaches deeper checks.
        let rounds = *pick(rng, &[1, 1, 1, 2, 2, 3, 4]);
        for _ in 0..rounds {
            let before = data.clone();
            let roll = rng.uniform();
            if roll < 0.6 {
                self.structured(rng, &mut data);
            } else if roll < 0.92 {
                let other = pick(rng, &self.corpus);
                bytes::mutate(rng, &mut data, other);
            } else {
                let other = pick(rng, &self.corpus);
                bytes::splice(rng, &mut data, other);
            }
            if data.len() > MAX_INPUT_BYTES {
                data = before;
            }
        }
        data
    }

    fn structured(&self, rng: &mut Rng, data: &mut Vec<u8>) {
        match self.format {
            Format::Json => json::mutate(rng, data),
            Format::Toml => toml::mutate(rng, data),
            Format::Csv => csv::mutate(rng, data),
            Format::Mcap => mcap::mutate(rng, data),
        }
    }
}

/// A uniformly drawn element of a non-empty slice.
pub(crate) fn pick<'a, T>(rng: &mut Rng, items: &'a [T]) -> &'a T {
    &items[rng.integer_in(0, items.len() as u64 - 1) as usize]
}

/// A random finite or non-finite f64 written as text: ordinary magnitudes, edges of the
/// representable range and of exact integers.
pub(crate) fn odd_float(rng: &mut Rng) -> String {
    match rng.integer_in(0, 5) {
        0 => format!("{}", rng.normal() * 10f64.powi(rng.integer_in(0, 12) as i32 - 6)),
        1 => format!("{:e}", f64::from_bits(rng.next_u64())),
        2 => format!("{}", f64::MAX * if rng.uniform() < 0.5 { 1.0 } else { -1.0 }),
        3 => format!("{:e}", f64::MIN_POSITIVE / 2f64.powi(rng.integer_in(0, 52) as i32)),
        4 => format!("{}", (1u64 << 53) + rng.integer_in(0, 3)),
        _ => format!("{}", rng.integer_in(0, 20) as f64 - 10.0),
    }
}
