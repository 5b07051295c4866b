//! Shards of a sweep: `--shard I/N` runs the cases whose number is
//! `I mod N`; `--shard env` takes I and N from a scheduler's task
//! (`BOOMSIM_SHARD=I/N`, a Slurm array task, a Kubernetes Indexed Job).

/// `--shard I/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// `--shard` as given: explicit, or from the scheduler's environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardSpec {
    Given(Shard),
    /// `env` (`None`) or `env/N`.
    FromEnv(Option<usize>),
}

impl ShardSpec {
    /// The shard, reading the environment through `env` if asked to.
    pub fn resolve(self, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, String> {
        match self {
            ShardSpec::Given(s) => Ok(s),
            ShardSpec::FromEnv(count) => Shard::from_env(count, env),
        }
    }
}

impl Shard {
    /// The shard of a scheduler's task, for `--shard env`, in this order:
    ///
    /// 1. `BOOMSIM_SHARD=I/N`, an explicit override: a resubmitted Slurm
    ///    array task (`BOOMSIM_SHARD=1/4 sbatch --array=1 ...`) is an array
    ///    of one task, whose own variables say shard 0 of 1 (issue 22: the
    ///    rerun of one shard ran the whole sweep).
    /// 2. A Slurm array task: (`SLURM_ARRAY_TASK_ID` less
    ///    `SLURM_ARRAY_TASK_MIN`) / `SLURM_ARRAY_TASK_STEP` (a stepped
    ///    array `--array=0-6:2` has ids 0, 2, 4, 6), of
    ///    `SLURM_ARRAY_TASK_COUNT`. Ids that are not MIN, MIN + STEP, ...
    ///    (a list such as `--array=1,5,9`) are refused, naming the override.
    /// 3. A Kubernetes Indexed Job pod: `JOB_COMPLETION_INDEX`, of
    ///    `BOOMSIM_SHARD_COUNT` (Kubernetes does not export `completions`).
    ///
    /// `count` (`--shard env/N`) overrides the count variables, and must
    /// agree with `BOOMSIM_SHARD`.
    pub fn from_env(
        count: Option<usize>,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Shard, String> {
        if let Some(given) = env("BOOMSIM_SHARD") {
            let shard =
                parse_shard(&given).map_err(|e| format!("--shard env: BOOMSIM_SHARD={e}"))?;
            return match count {
                Some(n) if n != shard.count => Err(format!(
                    "--shard env/{n}: BOOMSIM_SHARD={given} is a shard of {} shards, not of {n}",
                    shard.count
                )),
                _ => Ok(shard),
            };
        }
        let number =
            |key: &str| -> Result<Option<usize>, String> {
                match env(key) {
                    None => Ok(None),
                    Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| {
                        format!("--shard env: {key}={v} is not a non-negative integer")
                    }),
                }
            };
        let (index, slurm) = match (
            number("SLURM_ARRAY_TASK_ID")?,
            number("JOB_COMPLETION_INDEX")?,
        ) {
            (Some(id), _) => (slurm_array_index(id, &number)?, true),
            (None, Some(i)) => (i, false),
            (None, None) => {
                return Err(
                    "--shard env: neither BOOMSIM_SHARD (I/N, an explicit shard), \
                     SLURM_ARRAY_TASK_ID (a Slurm array task) nor JOB_COMPLETION_INDEX \
                     (a Kubernetes Indexed Job) is set; give --shard I/N"
                        .into(),
                )
            }
        };
        let count = match count {
            Some(n) => n,
            None => number("SLURM_ARRAY_TASK_COUNT")?
                .or(number("BOOMSIM_SHARD_COUNT")?)
                .ok_or(
                    "--shard env: the number of shards is not set: SLURM_ARRAY_TASK_COUNT \
                     (Slurm) or BOOMSIM_SHARD_COUNT (set it to the Indexed Job's \
                     completions), or give --shard env/N",
                )?,
        };
        if count > MAX_SHARDS {
            return Err(format!(
                "--shard env: {count} shards is more than MAX_SHARDS = {MAX_SHARDS}"
            ));
        }
        if count == 0 || index >= count {
            let why = if slurm {
                "; the array's task ids are not MIN, MIN+STEP, ... up to COUNT tasks \
                 (a list of ids?): use a range --array=A-B[:STEP], or set BOOMSIM_SHARD=I/N"
            } else {
                ""
            };
            return Err(format!(
                "--shard env: shard {index} of {count} is not 0 <= I < N{why}"
            ));
        }
        Ok(Shard { index, count })
    }
}

/// The position of Slurm array task `id` in its array:
/// (id - SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP.
fn slurm_array_index(
    id: usize,
    number: &dyn Fn(&str) -> Result<Option<usize>, String>,
) -> Result<usize, String> {
    let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
    let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
    let offset = id
        .checked_sub(min)
        .ok_or("--shard env: SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
    if offset % step != 0 {
        return Err(format!(
            "--shard env: SLURM_ARRAY_TASK_ID={id} is not SLURM_ARRAY_TASK_MIN={min} plus a \
             multiple of SLURM_ARRAY_TASK_STEP={step}; set BOOMSIM_SHARD=I/N"
        ));
    }
    Ok(offset / step)
}

pub fn parse_shard_spec(s: &str) -> Result<ShardSpec, String> {
    match s.trim() {
        "env" => Ok(ShardSpec::FromEnv(None)),
        t => match t.strip_prefix("env/") {
            Some(n) => match n.trim().parse::<usize>() {
                Ok(n) if n >= 1 => Ok(ShardSpec::FromEnv(Some(n))),
                _ => Err(format!("`{s}`: expected env/N with N >= 1, e.g. env/16")),
            },
            None => parse_shard(t).map(ShardSpec::Given),
        },
    }
}

/// The most shards a sweep may be split into: Kubernetes refuses an
/// Indexed Job with `backoffLimitPerIndex` and more completions, and
/// Slurm's default `MaxArraySize` is 1001. A merge keeps one flag per
/// shard; a summary named for more shards is refused.
pub const MAX_SHARDS: usize = 100_000;

pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let accepted = "expected I/N with 0 <= I < N <= 100000 (MAX_SHARDS), e.g. 3/16";
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: no '/' ({accepted})"))?;
    let index = i
        .trim()
        .parse::<usize>()
        .map_err(|_| format!("`{s}`: {accepted}"))?;
    let count = n
        .trim()
        .parse::<usize>()
        .map_err(|_| format!("`{s}`: {accepted}"))?;
    if count == 0 || index >= count || count > MAX_SHARDS {
        return Err(format!("`{s}`: {accepted}"));
    }
    Ok(Shard { index, count })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_shards_are_refused_with_what_is_accepted() {
        for bad in ["3", "3/3", "0/0", "-1/2", "a/b", "0/100001"] {
            let e = parse_shard(bad).unwrap_err();
            assert!(e.contains("0 <= I < N"), "{bad}: {e}");
        }
    }

    /// `--shard env` reads the scheduler's variables: a Slurm array (its
    /// task ids may start above 0) and a Kubernetes Indexed Job (whose
    /// completions count is not exported, hence BOOMSIM_SHARD_COUNT).
    #[test]
    fn shard_env_reads_slurm_and_kubernetes_indices() {
        assert_eq!(parse_shard_spec("env"), Ok(ShardSpec::FromEnv(None)));
        assert_eq!(parse_shard_spec("env/16"), Ok(ShardSpec::FromEnv(Some(16))));
        assert_eq!(
            parse_shard_spec("3/16"),
            Ok(ShardSpec::Given(Shard {
                index: 3,
                count: 16
            }))
        );
        assert!(parse_shard_spec("env/0").is_err());
        for (count, env, index, of) in [
            (
                None,
                &[
                    ("SLURM_ARRAY_TASK_ID", "5"),
                    ("SLURM_ARRAY_TASK_MIN", "1"),
                    ("SLURM_ARRAY_TASK_COUNT", "8"),
                ][..],
                4,
                8,
            ),
            (
                None,
                &[("JOB_COMPLETION_INDEX", "2"), ("BOOMSIM_SHARD_COUNT", "3")],
                2,
                3,
            ),
            (Some(4), &[("JOB_COMPLETION_INDEX", "3")], 3, 4),
        ] {
            assert_eq!(
                Shard::from_env(count, &vars(env)),
                Ok(Shard { index, count: of }),
                "{env:?}"
            );
        }
        for (vars, says) in [
            (vars(&[]), "JOB_COMPLETION_INDEX"),
            (
                vars(&[("JOB_COMPLETION_INDEX", "1")]),
                "BOOMSIM_SHARD_COUNT",
            ),
            (
                vars(&[("JOB_COMPLETION_INDEX", "3"), ("BOOMSIM_SHARD_COUNT", "3")]),
                "0 <= I < N",
            ),
            (
                vars(&[("SLURM_ARRAY_TASK_ID", "x")]),
                "SLURM_ARRAY_TASK_ID=x",
            ),
        ] {
            let e = Shard::from_env(None, &vars).unwrap_err();
            assert!(e.contains(says), "{e}");
        }
    }

    /// An environment holding `list` (name, value).
    fn vars(list: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let list: Vec<(String, String)> = list
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k: &str| {
            list.iter()
                .find(|(name, _)| name == k)
                .map(|(_, v)| v.clone())
        }
    }

    /// Regression test for issue 22, item 15: `sbatch --array=1` (the
    /// resubmission the job file advised) is an array of one task, whose
    /// variables say shard 0 of 1, and the whole sweep ran. The override
    /// BOOMSIM_SHARD=I/N comes before the scheduler's variables.
    #[test]
    fn a_resubmitted_array_task_runs_the_shard_boomsim_shard_names() {
        let resubmitted = vars(&[
            ("BOOMSIM_SHARD", "1/4"),
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "1"),
        ]);
        assert_eq!(
            Shard::from_env(None, &resubmitted),
            Ok(Shard { index: 1, count: 4 })
        );
        assert_eq!(
            Shard::from_env(Some(4), &resubmitted),
            Ok(Shard { index: 1, count: 4 })
        );
        let e = Shard::from_env(Some(8), &resubmitted).unwrap_err();
        assert!(
            e.contains("BOOMSIM_SHARD=1/4 is a shard of 4 shards, not of 8"),
            "{e}"
        );
        let e = Shard::from_env(None, &vars(&[("BOOMSIM_SHARD", "4/4")])).unwrap_err();
        assert!(
            e.contains("BOOMSIM_SHARD=`4/4`") && e.contains("0 <= I < N"),
            "{e}"
        );
    }

    /// Regression test for issue 22, item 17: `--array=0-6:2` has task ids
    /// 0, 2, 4, 6 and a count of 4; id 4 was read as shard 4 of 4 and
    /// refused. It is shard 2 of 4; an id off the step, or a list of ids
    /// whose positions the variables do not give, is refused saying why.
    #[test]
    fn a_stepped_array_task_is_its_position_in_the_array() {
        let task = |id: &str, min: &str, step: &str, count: &str| {
            Shard::from_env(
                None,
                &vars(&[
                    ("SLURM_ARRAY_TASK_ID", id),
                    ("SLURM_ARRAY_TASK_MIN", min),
                    ("SLURM_ARRAY_TASK_STEP", step),
                    ("SLURM_ARRAY_TASK_COUNT", count),
                ]),
            )
        };
        // The oracle: the position of each id in the list Slurm expands
        // --array=0-6:2 and --array=3-15:4 to.
        for (ids, min, step) in [([0, 2, 4, 6], "0", "2"), ([3, 7, 11, 15], "3", "4")] {
            for (position, id) in ids.iter().enumerate() {
                assert_eq!(
                    task(&id.to_string(), min, step, "4"),
                    Ok(Shard {
                        index: position,
                        count: 4
                    })
                );
            }
        }
        let e = task("3", "0", "2", "4").unwrap_err();
        assert!(
            e.contains("not SLURM_ARRAY_TASK_MIN=0 plus a multiple of"),
            "{e}"
        );
        // --array=1,5,9: step 1, ids beyond MIN + COUNT - 1.
        let e = task("9", "1", "1", "3").unwrap_err();
        assert!(
            e.contains("shard 8 of 3") && e.contains("BOOMSIM_SHARD=I/N"),
            "{e}"
        );
    }
}
