//! Zero-length anchor springs.

use super::{EngineError, ForceField, HessianSink, V3};

/// Zero-length springs tying nodes to anchor points (attachment of an organ
/// to its surroundings: hilum, ligaments). Energy `k/2 |x_n − p|²`.
pub struct Anchors {
    pub nodes: Vec<usize>,
    pub points: Vec<V3>,
    /// Stiffness per spring (N/mm).
    pub stiffness: f64,
}

impl ForceField for Anchors {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.nodes.iter().map(|&n| vec![n]).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self
            .nodes
            .iter()
            .zip(&self.points)
            .map(|(&n, p)| 0.5 * self.stiffness * (0..3).map(|i| (x[n][i] - p[i]).powi(2)).sum::<f64>())
            .sum())
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let k = self.stiffness;
        for (&n, p) in self.nodes.iter().zip(&self.points) {
            for i in 0..3 {
                grad[n][i] += k * (x[n][i] - p[i]);
            }
        }
        if let Some(h) = hess {
            let block = [[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]];
            for &n in &self.nodes {
                h.add_block(n, n, &block);
            }
        }
        self.energy(x)
    }
}
