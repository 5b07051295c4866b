//! The cases of a sweep: `--vary KEY=START:STOP:COUNT` ranges and their
//! cartesian product, numbered in product order (the last range varying
//! fastest), each case made from its number when it runs.

use super::Shard;

/// One `--vary` range.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub key: String,
    pub start: f64,
    pub stop: f64,
    pub count: usize,
}

impl Vary {
    /// The `i`-th value of the range (0 <= i < count), START and STOP
    /// included.
    pub fn value(&self, i: usize) -> f64 {
        if self.count == 1 || i == 0 {
            self.start
        } else if i + 1 == self.count {
            self.stop
        } else {
            self.start + (self.stop - self.start) * i as f64 / (self.count - 1) as f64
        }
    }
}

/// The most cases a sweep may have: a billion. At a millisecond a case
/// that is eleven days of one core; beyond it a sweep cannot finish, and a
/// typo in a COUNT is the likelier cause.
pub const MAX_SWEEP_CASES: usize = 1_000_000_000;

/// A grid a sweep cannot run, refused before any case.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error(
        "--vary {key}: unknown key; accepted keys are the dotted keys of the configuration \
         file, e.g. deployment.speed, solver.elements, beam.axial_stiffness"
    )]
    UnknownKey { key: String },
    /// The COUNTs of the ranges, whose product is beyond [`MAX_SWEEP_CASES`].
    #[error(
        "--vary: {} cases is beyond the limit of {MAX_SWEEP_CASES} (MAX_SWEEP_CASES); lower a COUNT",
        counts.join(" x ")
    )]
    TooManyCases { counts: Vec<String> },
}

/// The cases of a sweep: the cartesian product of the ranges, numbered in
/// product order (the last `--vary` varying fastest). Each case is made
/// from its number when it runs, so that a shard touches only its own
/// cases and no list of every case is ever held (issue 12: 1e7 cases took
/// 2 GB up front even with `--shard` selecting one).
#[derive(Debug, Clone)]
pub struct CaseGrid<'a> {
    vary: &'a [Vary],
    len: usize,
}

impl<'a> CaseGrid<'a> {
    /// Refuses a product beyond [`MAX_SWEEP_CASES`] and a key the
    /// configuration does not have, before any case runs.
    pub fn new(vary: &'a [Vary]) -> Result<CaseGrid<'a>, GridError> {
        if let Some(v) = vary.iter().find(|v| !crate::config::is_known_key(&v.key)) {
            return Err(GridError::UnknownKey { key: v.key.clone() });
        }
        let len = vary
            .iter()
            .try_fold(1usize, |n, v| n.checked_mul(v.count))
            .filter(|&n| n <= MAX_SWEEP_CASES)
            .ok_or_else(|| GridError::TooManyCases {
                counts: vary.iter().map(|v| v.count.to_string()).collect(),
            })?;
        Ok(CaseGrid { vary, len })
    }

    /// The number of cases.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never true as built: every COUNT is >= 1, and no ranges at all is
    /// one case, the base configuration.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The (key, value) pairs of case `index` (< len).
    pub fn case(&self, mut index: usize) -> Vec<(String, f64)> {
        let mut case: Vec<(String, f64)> = self
            .vary
            .iter()
            .rev()
            .map(|v| {
                let i = index % v.count;
                index /= v.count;
                (v.key.clone(), v.value(i))
            })
            .collect();
        case.reverse();
        case
    }

    /// The case numbers of `shard` (all without one), in order.
    pub fn numbers(&self, shard: Option<Shard>) -> std::iter::StepBy<std::ops::Range<usize>> {
        let (first, every) = shard.map_or((0, 1), |s| (s.index, s.count));
        (first.min(self.len)..self.len).step_by(every)
    }
}

pub fn parse_vary(s: &str) -> Result<Vary, String> {
    let accepted = "expected KEY=START:STOP:COUNT, e.g. deployment.speed=0.5:2.0:4";
    let (key, range) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: no '=' ({accepted})"))?;
    let key = key.trim();
    if key.split('.').count() != 2 || key.split('.').any(str::is_empty) {
        return Err(format!("`{s}`: the key must be SECTION.NAME ({accepted})"));
    }
    let parts: Vec<&str> = range.split(':').collect();
    let [start, stop, count] = parts.as_slice() else {
        return Err(format!("`{s}`: the range needs three fields ({accepted})"));
    };
    let number = |what: &str, text: &str| -> Result<f64, String> {
        text.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{s}`: {what} `{text}` is not a finite number ({accepted})"))
    };
    let start = number("START", start)?;
    let stop = number("STOP", stop)?;
    let count = count
        .trim()
        .parse::<usize>()
        .ok()
        .filter(|&c| c >= 1)
        .ok_or_else(|| format!("`{s}`: COUNT `{count}` is not an integer >= 1 ({accepted})"))?;
    Ok(Vary {
        key: key.to_string(),
        start,
        stop,
        count,
    })
}

/// A value as `--set` text: integral values without a fraction (so that
/// integer keys such as `solver.elements` accept them; float keys accept
/// integers too), others in a form TOML reads back exactly.
pub(crate) fn toml_number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v:?}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_ranges_are_refused_with_what_is_accepted() {
        for bad in [
            "speed=1:2:3",
            "deployment.speed",
            "deployment.speed=1:2",
            "deployment.speed=a:2:3",
            "deployment.speed=1:inf:3",
            "deployment.speed=1:2:0",
        ] {
            let e = parse_vary(bad).unwrap_err();
            assert!(e.contains("KEY=START:STOP:COUNT"), "{bad}: {e}");
        }
    }

    #[test]
    fn ranges_include_both_ends_and_the_product_varies_the_last_fastest() {
        let v = parse_vary("deployment.speed=0.5:2.0:4").unwrap();
        let values: Vec<f64> = (0..4).map(|i| v.value(i)).collect();
        assert_eq!(values, vec![0.5, 1.0, 1.5, 2.0]);
        assert_eq!(parse_vary("a.b=3:9:1").unwrap().value(0), 3.0);
        let vary = [
            parse_vary("deployment.speed=0:1:2").unwrap(),
            parse_vary("solver.elements=5:7:3").unwrap(),
        ];
        let grid = CaseGrid::new(&vary).unwrap();
        let flat: Vec<(f64, f64)> = grid
            .numbers(None)
            .map(|i| grid.case(i))
            .map(|c| (c[0].1, c[1].1))
            .collect();
        assert_eq!(
            flat,
            [(0., 5.), (0., 6.), (0., 7.), (1., 5.), (1., 6.), (1., 7.)]
        );
        assert_eq!(toml_number(12.0), "12");
        assert_eq!(toml_number(2.5e-4), "0.00025");
    }

    /// Issue 12: every case used to be allocated up front (2 GB at 1e7
    /// cases, abort at 1e8, with --shard selecting one). The oracle for
    /// the numbering is a nested loop over the ranges written here.
    #[test]
    fn cases_are_made_from_their_number_and_a_shard_touches_only_its_own() {
        let vary = [
            parse_vary("deployment.speed=0.1:0.2:3").unwrap(),
            parse_vary("solver.elements=4:8:2").unwrap(),
            parse_vary("beam.axial_stiffness=1e6:3e6:3").unwrap(),
        ];
        let grid = CaseGrid::new(&vary).unwrap();
        let mut nested = Vec::new();
        for a in 0..3 {
            for b in 0..2 {
                for c in 0..3 {
                    nested.push([vary[0].value(a), vary[1].value(b), vary[2].value(c)]);
                }
            }
        }
        assert_eq!(grid.len(), nested.len());
        for (i, want) in nested.iter().enumerate() {
            let got: Vec<f64> = grid.case(i).iter().map(|(_, v)| *v).collect();
            assert_eq!(got, want, "case {i}");
        }
        let shard: Vec<usize> = grid.numbers(Some(Shard { index: 2, count: 5 })).collect();
        assert_eq!(shard, [2, 7, 12, 17]);

        // 1e8 cases, one shard of 1e8: one case, made without the others.
        let huge = [parse_vary("deployment.speed=0.1:0.2:100000000").unwrap()];
        let grid = CaseGrid::new(&huge).unwrap();
        let mut mine = grid.numbers(Some(Shard {
            index: 99_999_999,
            count: 100_000_000,
        }));
        assert_eq!(mine.len(), 1);
        assert_eq!(
            grid.case(mine.next().unwrap()),
            [("deployment.speed".into(), 0.2)]
        );
    }

    #[test]
    fn unknown_keys_and_impossible_case_counts_are_refused_before_any_case() {
        let e = CaseGrid::new(&[parse_vary("deployment.sped=0.1:0.2:2").unwrap()]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--vary deployment.sped: unknown key"),
            "{e}"
        );
        let big = parse_vary("deployment.speed=0.1:0.2:100000").unwrap();
        let e = CaseGrid::new(&[big.clone(), big.clone()]).unwrap_err();
        assert!(
            e.to_string()
                .contains("100000 x 100000 cases is beyond the limit of 1000000000"),
            "{e}"
        );
        // usize overflow of the product is the same refusal, not a wrap.
        let e = CaseGrid::new(&vec![big; 4]).unwrap_err();
        assert!(e.to_string().contains("beyond the limit"), "{e}");
    }
}
