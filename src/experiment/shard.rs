//! Shards: split the jobs of one invocation (`run FILE`, `reproduce <id>|all`) into N parts by an
//! estimate of their cost, so N processes — Slurm array tasks, or anything else — compute
//! disjoint shares into one cache and a merge (`--cached-only`) tabulates them.
//!
//! The unit of work is a job *group* (open-loop jobs that share one simulation; one closed-loop
//! job otherwise), identified by (experiment, group index in plan order). The partition is the
//! longest-processing-time-first rule with ties broken by position: a pure function of the plans,
//! so every task computes the same assignment without talking to the others.

pub use super::groups::Assignment;
use super::groups::groups;
use super::plan::{Plan, Point};
use super::spec::SensorKind;

/// Shard `index` of `count` (`0 ≤ index < count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// The Slurm variables a `--shard slurm` task reads.
pub const SLURM_TASK_ID: &str = "SLURM_ARRAY_TASK_ID";
pub const SLURM_TASK_COUNT: &str = "SLURM_ARRAY_TASK_COUNT";

impl Shard {
    /// `K/N`, or `slurm` (read from `env`: the array must be `--array=0-(N-1)`, so the task id is
    /// the shard index and the task count is N).
    pub fn parse(text: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard, String> {
        let (k, n) = if text == "slurm" {
            let get = |v: &str| {
                env(v).ok_or_else(|| {
                    format!("--shard slurm: {v} is not set (run inside `sbatch --array=0-(N-1)`)")
                })
            };
            (get(SLURM_TASK_ID)?, get(SLURM_TASK_COUNT)?)
        } else {
            let (k, n) = text
                .split_once('/')
                .ok_or_else(|| format!("--shard '{text}': expected K/N (e.g. 0/4) or slurm"))?;
            (k.to_owned(), n.to_owned())
        };
        let num = |s: &str, what: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| format!("--shard {text}: {what} '{s}' is not a non-negative integer"))
        };
        let (index, count) = (num(&k, "index")?, num(&n, "count")?);
        if count == 0 || index >= count {
            return Err(format!(
                "--shard {text}: index {index} is outside [0, {count}) (the array must be --array=0-{})",
                count.max(1) - 1
            ));
        }
        Ok(Shard { index, count })
    }
}

/// Relative cost of one group: frames × pupil pixels × a sensor factor, plus the science
/// camera, plus a share per extra lane (lanes reuse the simulation and add a reconstruction).
pub fn group_cost(point: &Point, lanes: usize) -> f64 {
    let c = &point.config;
    let frames = (c.loop_.warmup_frames + c.loop_.exposure_frames) as f64;
    let px = (point.resolved.pupil_px * point.resolved.pupil_px) as f64;
    let sensor = match c.wfs.kind {
        SensorKind::Diffractive => 4.0,
        SensorKind::Geometric | SensorKind::GeometricNoisy => 1.0,
        // 2·nTheta transforms of the whole detector plane per frame.
        SensorKind::Pyramid => 8.0,
    };
    let camera = if c.outputs.psf { 2.0 } else { 0.5 };
    frames * px * (sensor + camera + 0.5 * lanes.saturating_sub(1) as f64)
}

/// Shard of each unit, longest processing time first (ties by position), over `count` shards.
pub fn partition(costs: &[f64], count: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; count.max(1)];
    let mut shard_of = vec![0; costs.len()];
    for u in order {
        let (s, _) = load
            .iter()
            .enumerate()
            .min_by(|(i, a), (j, b)| a.total_cmp(b).then(i.cmp(j)))
            .expect("count ≥ 1");
        load[s] += costs[u];
        shard_of[u] = s;
    }
    shard_of
}

/// The share of `shard` among all groups of `plans` (partitioned jointly, so a sharded
/// `reproduce all` balances across experiments).
pub fn assign(plans: &[&Plan], shard: Shard) -> Assignment {
    let mut units: Vec<(String, usize, f64)> = Vec::new();
    for plan in plans {
        for (g, jobs) in groups(plan).iter().enumerate() {
            let cost = group_cost(&plan.points[jobs[0].0], jobs.len());
            units.push((plan.name.clone(), g, cost));
        }
    }
    let costs: Vec<f64> = units.iter().map(|u| u.2).collect();
    let shard_of = partition(&costs, shard.count);
    let mut out = Assignment {
        total_cost: costs.iter().sum(),
        ..Default::default()
    };
    for ((name, g, cost), s) in units.into_iter().zip(shard_of) {
        if s == shard.index {
            out.groups.entry(name).or_default().push(g);
            out.cost += cost;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn every_unit_lands_in_exactly_one_shard_and_the_split_is_stable() {
        // Costs with ties, spread over four orders of magnitude.
        let costs: Vec<f64> = (0..97)
            .map(|i: i32| ((i * 37) % 11) as f64 * 10f64.powi(i % 4) + 1.0)
            .collect();
        for n in 1..=64 {
            let a = partition(&costs, n);
            assert_eq!(a, partition(&costs, n), "same plan, same shards");
            assert!(a.iter().all(|&s| s < n));
            let mut seen = vec![0; costs.len()];
            for k in 0..n {
                for (u, _) in a.iter().enumerate().filter(|(_, s)| **s == k) {
                    seen[u] += 1;
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "n = {n}");
            // LPT bound: no shard above the mean plus the largest unit.
            let max = costs.iter().copied().fold(0.0, f64::max);
            let mean = costs.iter().sum::<f64>() / n as f64;
            for k in 0..n {
                let load: f64 = (0..costs.len())
                    .filter(|&u| a[u] == k)
                    .map(|u| costs[u])
                    .sum();
                assert!(load <= mean + max + 1e-9, "n = {n}, shard {k}: {load}");
            }
        }
    }

    #[test]
    fn shard_arguments_and_slurm_variables() {
        let none = env(&[]);
        assert_eq!(Shard::parse("2/5", &none), Ok(Shard { index: 2, count: 5 }));
        for bad in ["5/5", "1/0", "-1/3", "a/3", "3", "1/x"] {
            assert!(Shard::parse(bad, &none).is_err(), "{bad}");
        }
        let e = Shard::parse("slurm", &none).unwrap_err();
        assert!(e.contains(SLURM_TASK_ID), "{e}");
        let ok = env(&[(SLURM_TASK_ID, "3"), (SLURM_TASK_COUNT, "4")]);
        assert_eq!(Shard::parse("slurm", &ok), Ok(Shard { index: 3, count: 4 }));
        let outside = env(&[(SLURM_TASK_ID, "4"), (SLURM_TASK_COUNT, "4")]);
        let e = Shard::parse("slurm", &outside).unwrap_err();
        assert!(e.contains("outside [0, 4)"), "{e}");
        let no_count = env(&[(SLURM_TASK_ID, "0")]);
        assert!(
            Shard::parse("slurm", &no_count)
                .unwrap_err()
                .contains(SLURM_TASK_COUNT)
        );
    }
}
