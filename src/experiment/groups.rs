//! The unit of work: the jobs of a plan (sweep point × seed) grouped so that jobs sharing one
//! simulation run together (open-loop jobs that differ only in their reconstructor; one
//! closed-loop job otherwise), and a selection of groups one process computes ([`Assignment`],
//! made by `shard`).

use super::plan::Plan;
use crate::control::LoopMode;
use std::collections::BTreeMap;

/// Jobs sharing one simulation: `(point, seed)` pairs, in a fixed order (the unit of sharding).
pub fn groups(plan: &Plan) -> Vec<Vec<(usize, u64)>> {
    let mut groups: Vec<(String, Vec<(usize, u64)>)> = Vec::new();
    for &seed in &plan.seeds {
        for p in &plan.points {
            let c = &p.config;
            if c.loop_.mode == LoopMode::Open {
                let key = format!(
                    "{seed}|{}",
                    serde_json::to_string(&(
                        &c.telescope,
                        &c.wfs,
                        &c.source,
                        &c.science,
                        &c.atmosphere,
                        &c.loop_
                    ))
                    .expect("serialisable")
                );
                if let Some(g) = groups.iter_mut().find(|(k, _)| *k == key) {
                    g.1.push((p.index, seed));
                    continue;
                }
                groups.push((key, vec![(p.index, seed)]));
            } else {
                groups.push((String::new(), vec![(p.index, seed)]));
            }
        }
    }
    groups.into_iter().map(|(_, g)| g).collect()
}

/// Which groups of which experiment one process computes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Assignment {
    /// experiment name → group indices (plan order) of this shard.
    pub groups: BTreeMap<String, Vec<usize>>,
    /// Estimated cost of this shard and of the whole invocation.
    pub cost: f64,
    pub total_cost: f64,
}

impl Assignment {
    /// Whether this shard computes group `g` of experiment `name`.
    pub fn has(&self, name: &str, g: usize) -> bool {
        self.groups.get(name).is_some_and(|v| v.contains(&g))
    }
}
