//! Random-walk descriptors (annex G §III-C): from every vertex, n walks of depth m that store
//! the class labels they visit, never stepping straight back to the vertex they came from;
//! duplicate walks are removed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::WalkConfig;
use crate::graph::SemanticGraph;

/// Label of a walk that reached a dead end (a vertex whose only neighbour is the one it came
/// from, or none): the walk stops and the rest of its row is this.
pub const END: u8 = u8::MAX;

/// Longest walk: the seed label and 7 steps fill a u64.
pub const MAX_DEPTH: usize = 7;

/// Every vertex's unique walks, each packed in a u64 (seed label in the low byte), sorted.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Descriptors {
    /// Per vertex, sorted and deduplicated.
    pub walks: Vec<Vec<u64>>,
}

/// Packs a row of labels (the seed first).
pub fn pack(labels: &[u8]) -> u64 {
    labels
        .iter()
        .enumerate()
        .fold(0, |acc, (i, &l)| acc | (u64::from(l) << (8 * i)))
}

/// The labels of a packed walk of `depth` steps.
pub fn unpack(walk: u64, depth: usize) -> Vec<u8> {
    (0..=depth).map(|i| (walk >> (8 * i)) as u8).collect()
}

/// One walk from `start`: the vertices visited after it, at most `depth` (fewer at a dead end).
pub fn random_walk(
    graph: &SemanticGraph,
    start: usize,
    depth: usize,
    rng: &mut ChaCha8Rng,
    path: &mut Vec<usize>,
) {
    path.clear();
    let (mut prev, mut at) = (usize::MAX, start);
    for _ in 0..depth {
        let options = &graph.adjacency[at];
        // No immediate return: the vertex just left is not a candidate.
        let allowed = options.len() - usize::from(options.contains(&prev));
        if allowed == 0 {
            return;
        }
        let mut pick = rng.random_range(0..allowed);
        let mut next = usize::MAX;
        for &n in options {
            if n == prev {
                continue;
            }
            if pick == 0 {
                next = n;
                break;
            }
            pick -= 1;
        }
        path.push(next);
        prev = at;
        at = next;
    }
}

/// The descriptors of every vertex of a graph, seeded by the config.
pub fn describe(graph: &SemanticGraph, config: &WalkConfig) -> Descriptors {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut path = Vec::with_capacity(config.depth);
    let mut labels = [END; MAX_DEPTH + 1];
    let walks = (0..graph.vertices.len())
        .map(|v| {
            let mut rows = Vec::with_capacity(config.walks);
            for _ in 0..config.walks {
                random_walk(graph, v, config.depth, &mut rng, &mut path);
                labels.fill(END);
                labels[0] = graph.vertices[v].class;
                for (slot, &p) in labels[1..].iter_mut().zip(&path) {
                    *slot = graph.vertices[p].class;
                }
                rows.push(pack(&labels[..=config.depth]));
            }
            rows.sort_unstable();
            rows.dedup();
            rows
        })
        .collect();
    Descriptors { walks }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Vertex;
    use nalgebra::Point3;

    fn graph(classes: &[u8], edges: &[(usize, usize)]) -> SemanticGraph {
        SemanticGraph::from_parts(
            classes
                .iter()
                .map(|&class| Vertex {
                    class,
                    position: Point3::origin(),
                })
                .collect(),
            edges,
        )
    }

    #[test]
    fn walks_never_return_immediately() {
        // A wheel: hub 0 and a rim of 6, so every vertex has ≥ 3 neighbours.
        let mut edges: Vec<(usize, usize)> = (1..=6).map(|i| (0, i)).collect();
        edges.extend((1..=6).map(|i| (i, i % 6 + 1)));
        let g = graph(&[1, 2, 3, 2, 3, 2, 3], &edges);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut path = Vec::new();
        for start in 0..7 {
            for _ in 0..500 {
                random_walk(&g, start, 5, &mut rng, &mut path);
                assert_eq!(path.len(), 5);
                let full: Vec<usize> = std::iter::once(start).chain(path.iter().copied()).collect();
                for w in full.windows(3) {
                    assert_ne!(w[0], w[2], "returned immediately: {full:?}");
                }
                for w in full.windows(2) {
                    assert!(g.adjacency[w[0]].contains(&w[1]), "not an edge: {full:?}");
                }
            }
        }
    }

    #[test]
    fn dead_ends_stop_the_walk() {
        // A path 0 - 1 - 2: from 0 the walk must go to 1, then 2, then stop.
        let g = graph(&[1, 2, 3], &[(0, 1), (1, 2)]);
        let d = describe(
            &g,
            &WalkConfig {
                walks: 50,
                depth: 3,
                seed: 1,
            },
        );
        assert_eq!(d.walks[0], vec![pack(&[1, 2, 3, END])]);
        assert_eq!(unpack(d.walks[1][0], 3)[0], 2);
        // From the middle: to either end, then stuck.
        assert_eq!(d.walks[1], {
            let mut v = vec![pack(&[2, 1, END, END]), pack(&[2, 3, END, END])];
            v.sort_unstable();
            v
        });
    }

    #[test]
    fn duplicates_are_removed_and_seeds_reproduce() {
        let mut edges: Vec<(usize, usize)> = (1..=6).map(|i| (0, i)).collect();
        edges.extend((1..=6).map(|i| (i, i % 6 + 1)));
        let g = graph(&[1, 2, 3, 2, 3, 2, 3], &edges);
        let cfg = WalkConfig {
            walks: 200,
            depth: 3,
            seed: 9,
        };
        let d = describe(&g, &cfg);
        for rows in &d.walks {
            assert!(rows.windows(2).all(|w| w[0] < w[1]), "sorted, no duplicate");
            // Labels 2 and 3 alternate on the rim: far fewer label rows than walks.
            assert!(rows.len() < 200 && !rows.is_empty());
        }
        assert_eq!(d, describe(&g, &cfg));
    }
}
