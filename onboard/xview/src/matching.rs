//! Descriptor matching (annex G §III-D): the similarity of a query and a database vertex is the
//! number of identical walks in their descriptors, normalised to 0-1; each query vertex keeps its
//! k best database vertices. Identical walks are found through a hash index of the database.

use std::collections::HashMap;

use crate::config::MatchConfig;
use crate::walks::Descriptors;

/// A candidate association of a query vertex with a database vertex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Query vertex.
    pub query: usize,
    /// Database vertex.
    pub database: usize,
    /// Shared walks over the larger descriptor's walk count, 0-1.
    pub similarity: f64,
}

/// The database's walks indexed by walk: which vertices have each one.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkIndex {
    vertices_of: HashMap<u64, Vec<u32>>,
    sizes: Vec<usize>,
}

impl WalkIndex {
    /// Indexes a database graph's descriptors.
    pub fn new(descriptors: &Descriptors) -> Self {
        let mut vertices_of: HashMap<u64, Vec<u32>> = HashMap::new();
        for (v, rows) in descriptors.walks.iter().enumerate() {
            for &w in rows {
                vertices_of.entry(w).or_default().push(v as u32);
            }
        }
        Self {
            vertices_of,
            sizes: descriptors.walks.iter().map(Vec::len).collect(),
        }
    }

    /// Vertices indexed.
    pub fn len(&self) -> usize {
        self.sizes.len()
    }

    /// Whether no vertex is indexed.
    pub fn is_empty(&self) -> bool {
        self.sizes.is_empty()
    }
}

/// The top-k matches of every query vertex, best first per vertex, query vertices in order.
/// Normalising by the larger descriptor keeps a database vertex with many distinct walks (a hub)
/// from matching everything.
pub fn match_descriptors(
    query: &Descriptors,
    index: &WalkIndex,
    config: &MatchConfig,
) -> Vec<Match> {
    let mut shared = vec![0u32; index.len()];
    let mut touched: Vec<u32> = Vec::new();
    let mut out = Vec::new();
    let mut best: Vec<Match> = Vec::new();
    for (q, rows) in query.walks.iter().enumerate() {
        for w in rows {
            if let Some(vs) = index.vertices_of.get(w) {
                for &v in vs {
                    if shared[v as usize] == 0 {
                        touched.push(v);
                    }
                    shared[v as usize] += 1;
                }
            }
        }
        best.clear();
        for &v in &touched {
            let v = v as usize;
            let denom = rows.len().max(index.sizes[v]).max(1);
            let similarity = f64::from(shared[v]) / denom as f64;
            shared[v] = 0;
            if similarity >= config.min_similarity {
                best.push(Match {
                    query: q,
                    database: v,
                    similarity,
                });
            }
        }
        touched.clear();
        // Best first; ties by the lower database index, so the result does not depend on the
        // hash map's order.
        best.sort_by(|a, b| {
            b.similarity
                .total_cmp(&a.similarity)
                .then(a.database.cmp(&b.database))
        });
        out.extend(best.iter().take(config.top_k));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::WalkConfig;
    use crate::graph::{SemanticGraph, Vertex};
    use crate::walks::describe;
    use nalgebra::Point3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random geometric-ish graph of 60 vertices with 8 classes.
    fn random_graph(seed: u64) -> SemanticGraph {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let vertices: Vec<Vertex> = (0..60)
            .map(|_| Vertex {
                class: rng.random_range(1..9),
                position: Point3::origin(),
            })
            .collect();
        let mut edges = Vec::new();
        for a in 0..60 {
            for _ in 0..2 {
                edges.push((a, rng.random_range(0..60)));
            }
        }
        SemanticGraph::from_parts(vertices, &edges)
    }

    #[test]
    fn identical_graphs_match_each_vertex_to_itself() {
        let g = random_graph(3);
        let cfg = WalkConfig {
            walks: 200,
            depth: 3,
            seed: 4,
        };
        let d = describe(&g, &cfg);
        let index = WalkIndex::new(&d);
        let m = match_descriptors(
            &d,
            &index,
            &MatchConfig {
                top_k: 1,
                min_similarity: 0.0,
            },
        );
        assert_eq!(m.len(), 60);
        for (q, m) in m.iter().enumerate() {
            assert_eq!(m.query, q);
            assert!((m.similarity - 1.0).abs() < 1e-12, "{m:?}");
        }
        // Ties (two vertices with the same descriptor) aside, the best match is the vertex itself.
        let selves = m.iter().filter(|m| m.database == m.query).count();
        let unique = (0..60)
            .filter(|&v| (0..60).all(|u| u == v || d.walks[u] != d.walks[v]))
            .count();
        assert!(
            unique > 40,
            "the test graph is too regular: {unique} unique"
        );
        assert!(
            selves >= unique,
            "{selves} self-matches, {unique} unique descriptors"
        );
    }

    #[test]
    fn top_k_keeps_the_best_in_order_and_other_graphs_match_less() {
        let g = random_graph(3);
        let cfg = WalkConfig {
            walks: 200,
            depth: 3,
            seed: 4,
        };
        let index = WalkIndex::new(&describe(&g, &cfg));
        let other = describe(&random_graph(8), &cfg);
        let m = match_descriptors(
            &other,
            &index,
            &MatchConfig {
                top_k: 3,
                min_similarity: 0.0,
            },
        );
        for q in 0..60 {
            let mine: Vec<&Match> = m.iter().filter(|m| m.query == q).collect();
            assert!(mine.len() <= 3);
            assert!(mine.windows(2).all(|w| w[0].similarity >= w[1].similarity));
        }
        let mean = m.iter().map(|m| m.similarity).sum::<f64>() / m.len() as f64;
        assert!(mean < 0.9, "unrelated graphs are less similar: {mean}");
    }
}
