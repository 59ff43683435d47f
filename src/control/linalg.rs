//! Dense linear algebra the controllers need: the matrix exponential.
// OWNER: control-linalg helper.

use nalgebra::{Const, DimMin, SMatrix};

/// Matrix exponential `e^M` by scaling and squaring with a [13/13] Padé
/// approximant (Higham 2005, the algorithm of `scipy.linalg.expm`).
pub fn expm<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let _ = m;
    todo!("control-linalg helper")
}
