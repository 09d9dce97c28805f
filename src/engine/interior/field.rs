//! The interior as a force field of the engine.

use crate::math::V3;

use super::*;

/// The interior as a force field of the engine: every tetrahedron an element.
pub struct Interior {
    pub law: Demiray3d,
    pub elements: Vec<TetElement>,
    /// Per-element gradients of the parallel pass.
    scratch: std::sync::Mutex<Vec<[V3; 4]>>,
}

impl Interior {
    /// Elements on `tets` (vertex positions are the stress-free state).
    pub fn new(law: Demiray3d, vertices: &[V3], tets: &[[usize; 4]]) -> Result<Self, InteriorError> {
        let elements = tets
            .iter()
            .enumerate()
            .map(|(i, t)| TetElement::new(i, *t, [vertices[t[0]], vertices[t[1]], vertices[t[2]], vertices[t[3]]]))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { law, elements, scratch: Default::default() })
    }
}

impl From<InteriorError> for crate::engine::solver::EngineError {
    fn from(e: InteriorError) -> Self {
        crate::engine::solver::EngineError::Element(e.to_string())
    }
}

impl crate::engine::solver::ForceField for Interior {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.elements.iter().map(|e| e.nodes.to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, crate::engine::solver::EngineError> {
        crate::engine::solver::parallel_energy(&self.elements, |e| Ok(e.energy(&self.law, x)?))
    }

    fn accumulate(
        &self,
        x: &[V3],
        grad: &mut [V3],
        hess: Option<&mut crate::engine::solver::HessianSink>,
    ) -> Result<f64, crate::engine::solver::EngineError> {
        crate::engine::solver::assemble_elements(
            &self.elements,
            |e| e.nodes,
            |e, g, h| Ok(e.evaluate(&self.law, x, g, h)?),
            &self.scratch,
            grad,
            hess,
        )
    }
}
