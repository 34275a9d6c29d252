//! Shards: a fixed split of an experiment's (arm, trial) pairs, so that any machine computes the
//! same share of it. The pairs of every experiment of a run are numbered in order (experiment,
//! then arm, then trial); shard `I/N` takes the pairs whose number is `I − 1` modulo `N`, which
//! spreads every arm over all shards.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::experiment::Experiment;

/// Shard `index` of `count` (`index` counts from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, `1..=count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;

    /// `I/N` with `1 ≤ I ≤ N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let expected = "expected I/N with 1 ≤ I ≤ N, like 2/4";
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: {expected}"))?;
        let (Ok(index), Ok(count)) = (i.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
            return Err(format!("`{s}`: {expected}"));
        };
        if index == 0 || count == 0 || index > count {
            return Err(format!("`{s}`: {expected}"));
        }
        Ok(Self { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Whether pair number `pair` (0-based, over the whole run) is this shard's.
    pub fn owns(&self, pair: usize) -> bool {
        pair % self.count == self.index - 1
    }
}

/// Every (experiment, arm, trial) of a run, in the order pairs are numbered.
pub fn all_pairs(experiments: &[Experiment]) -> Vec<(usize, usize, usize)> {
    experiments
        .iter()
        .enumerate()
        .flat_map(|(e, exp)| {
            (0..exp.arms.len()).flat_map(move |a| (0..exp.trials).map(move |t| (e, a, t)))
        })
        .collect()
}

/// The (arm, trial) pairs of each experiment that `shard` runs (all of them without a shard).
pub fn share(experiments: &[Experiment], shard: Option<Shard>) -> Vec<Vec<(usize, usize)>> {
    let mut per: Vec<Vec<(usize, usize)>> = vec![Vec::new(); experiments.len()];
    for (n, (e, a, t)) in all_pairs(experiments).into_iter().enumerate() {
        if shard.is_none_or(|s| s.owns(n)) {
            per[e].push((a, t));
        }
    }
    per
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_bad_ones_are_refused() {
        assert_eq!("2/4".parse(), Ok(Shard { index: 2, count: 4 }));
        for bad in ["0/2", "3/2", "a/b", "2", "1/0", "/", "-1/2"] {
            let e = bad.parse::<Shard>().expect_err(bad);
            assert!(e.contains("I/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_shards_split_every_pair_once_and_spread_the_arms() {
        let experiments =
            crate::experiment::file::preset("all", &Default::default()).expect("presets");
        let every: usize = share(&experiments, None).iter().map(Vec::len).sum();
        assert_eq!(every, (3 + 2 + 2) * 24);
        let mut seen = std::collections::HashSet::new();
        for i in 1..=5 {
            let shard = Shard { index: i, count: 5 };
            let mine = share(&experiments, Some(shard));
            // every arm of every experiment has trials in every shard
            for (e, pairs) in mine.iter().enumerate() {
                for a in 0..experiments[e].arms.len() {
                    assert!(
                        pairs.iter().any(|&(b, _)| b == a),
                        "shard {shard} exp {e} arm {a}"
                    );
                }
                for p in pairs {
                    assert!(seen.insert((e, *p)), "{p:?} twice");
                }
            }
        }
        assert_eq!(seen.len(), every);
    }
}
