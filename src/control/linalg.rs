//! Dense linear algebra the controllers need: the matrix exponential.
//!
//! The exact zero-order-hold discretisation of thesis 3.2 reads `Phi` and
//! `Gamma` off `expm([[A, B], [0, 0]] T_d)`, so `expm` is
//! the one numerically delicate primitive here. It is generic over the (fixed)
//! size so that the 19 x 19 block matrix stays on the stack.

use nalgebra::{Const, DimMin, SMatrix};

/// Matrix 1-norm (largest absolute column sum), the norm Higham's `theta_m`
/// bounds are stated in.
pub fn norm1<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    let mut best = 0.0_f64;
    for j in 0..C {
        let mut s = 0.0;
        for i in 0..R {
            s += m[(i, j)].abs();
        }
        // `f64::max` would drop a NaN column sum; keep it visible instead.
        if s.is_nan() {
            return f64::NAN;
        }
        best = best.max(s);
    }
    best
}

/// Padé coefficients `b_0..b_m` of Higham (2005), Table 2.1 / Algorithm 2.3.
const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B7: [f64; 8] = [
    17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0,
];
const B9: [f64; 10] = [
    17643225600.0,
    8821612800.0,
    2075673600.0,
    302702400.0,
    30270240.0,
    2162160.0,
    110880.0,
    3960.0,
    90.0,
    1.0,
];
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];
/// `theta_m`: the largest 1-norm for which the [m/m] Padé approximant is
/// accurate to double precision (Higham 2005, Table 2.3), m = 3, 5, 7, 9, 13.
#[allow(clippy::excessive_precision)] // digits as printed by Higham (2005)
const THETA: [f64; 5] = [
    1.495585217958292e-2,
    2.539398330063230e-1,
    9.504178996162932e-1,
    2.097847961257068e0,
    5.371920351148152e0,
];

/// Matrix exponential `e^M` by scaling and squaring with a [13/13] Padé
/// approximant (Higham 2005, the algorithm of `scipy.linalg.expm`).
///
/// Following Higham's Algorithm 2.3: if `||M||_1 <= theta_m` for m in
/// {3, 5, 7, 9} the [m/m] approximant is used without scaling; otherwise
/// `M` is scaled by `2^-s` so that `||M 2^-s||_1 <= theta_13`, the [13/13]
/// approximant `r = (V - U)^-1 (V + U)` is formed with an LU solve (no explicit
/// inverse) and squared `s` times.
///
/// Never panics: a non-finite input, or a singular `V - U` (impossible in exact
/// arithmetic within the `theta_m` bounds), gives a matrix of NaN so that the
/// caller's finiteness checks catch it.
pub fn expm<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let nan = SMatrix::<f64, N, N>::from_element(f64::NAN);
    let norm = norm1(m);
    if !norm.is_finite() {
        return nan;
    }
    let ident = SMatrix::<f64, N, N>::identity();
    if norm == 0.0 {
        return ident;
    }
    let a2 = m * m;
    // Low-degree approximants: U = M * sum b_odd M^2j, V = sum b_even M^2j.
    let low = |b: &[f64]| -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
        let mut pow = ident;
        let mut u = ident * b[1];
        let mut v = ident * b[0];
        let mut j = 2;
        while j < b.len() {
            pow = if j == 2 { a2 } else { pow * a2 };
            u += pow * b[j + 1];
            v += pow * b[j];
            j += 2;
        }
        (m * u, v)
    };
    let (u, v, squarings) = if norm <= THETA[0] {
        let (u, v) = low(&B3);
        (u, v, 0)
    } else if norm <= THETA[1] {
        let (u, v) = low(&B5);
        (u, v, 0)
    } else if norm <= THETA[2] {
        let (u, v) = low(&B7);
        (u, v, 0)
    } else if norm <= THETA[3] {
        let (u, v) = low(&B9);
        (u, v, 0)
    } else {
        // s = max(0, ceil(log2(||M|| / theta_13))).
        let s = (norm / THETA[4]).log2().ceil().max(0.0) as i32;
        let scale = 0.5_f64.powi(s);
        let a1 = m * scale;
        let a2 = a2 * (scale * scale);
        let a4 = a2 * a2;
        let a6 = a4 * a2;
        let b = &B13;
        let u_in = a6 * (a6 * b[13] + a4 * b[11] + a2 * b[9])
            + a6 * b[7]
            + a4 * b[5]
            + a2 * b[3]
            + ident * b[1];
        let u = a1 * u_in;
        let v = a6 * (a6 * b[12] + a4 * b[10] + a2 * b[8])
            + a6 * b[6]
            + a4 * b[4]
            + a2 * b[2]
            + ident * b[0];
        (u, v, s)
    };
    let lu = (v - u).lu();
    let mut r = v + u;
    if !lu.solve_mut(&mut r) {
        return nan;
    }
    for _ in 0..squarings {
        r = r * r;
    }
    if r.iter().all(|x| x.is_finite()) {
        r
    } else {
        nan
    }
}

/// Groups of indices that the matrices couple: the connected components of
/// the undirected graph with an edge `i - j` wherever any of `mats` has a
/// nonzero (or NaN) `(i, j)` or `(j, i)` element. Each group is ascending;
/// groups are ordered by their smallest index.
///
/// Why: after a symmetric permutation the matrices are block diagonal with
/// these groups as blocks, so a Riccati or eigenvalue problem splits exactly
/// into independent smaller ones. The hover model of thesis eq. 3.2/3.3 with
/// the diagonal weights of Table 3.1 splits into the x, y, z and yaw channels
/// (5 + 5 + 3 + 2 states), which makes a DARE solve about ten times cheaper.
/// Exact zeros survive [`expm`], LU solves and products, so the split is
/// exact, not a thresholded approximation.
pub fn coupled_blocks<const N: usize>(mats: &[&SMatrix<f64, N, N>]) -> Vec<Vec<usize>> {
    let mut parent: [usize; N] = std::array::from_fn(|i| i);
    fn root<const N: usize>(parent: &mut [usize; N], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for m in mats {
        for j in 0..N {
            for i in 0..N {
                if i != j && m[(i, j)] != 0.0 {
                    let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                    if ri != rj {
                        parent[ri.max(rj)] = ri.min(rj);
                    }
                }
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of_root = [usize::MAX; N];
    for i in 0..N {
        let r = root(&mut parent, i);
        if group_of_root[r] == usize::MAX {
            group_of_root[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[group_of_root[r]].push(i);
    }
    groups
}

/// `with_block_size!(n, f(args), otherwise)` calls `f::<n>(args)` for a
/// runtime size `n` in 1..=19 (19 = the ZOH block matrix), so that each block
/// of a split problem runs on stack matrices of its own size; `otherwise` for
/// any other `n`.
macro_rules! with_block_size {
    ($n:expr, $f:ident ( $($arg:expr),* ), $otherwise:expr) => {
        match $n {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            9 => $f::<9>($($arg),*),
            10 => $f::<10>($($arg),*),
            11 => $f::<11>($($arg),*),
            12 => $f::<12>($($arg),*),
            13 => $f::<13>($($arg),*),
            14 => $f::<14>($($arg),*),
            15 => $f::<15>($($arg),*),
            16 => $f::<16>($($arg),*),
            17 => $f::<17>($($arg),*),
            18 => $f::<18>($($arg),*),
            19 => $f::<19>($($arg),*),
            _ => $otherwise,
        }
    };
}
pub(crate) use with_block_size;

/// `e^M` of a `B x B` block read through `get`, written through `put`
/// (block-local indices; closures so that the full size stays free).
fn expm_block<const B: usize>(
    get: &dyn Fn(usize, usize) -> f64,
    put: &mut dyn FnMut(usize, usize, f64),
) where
    Const<B>: DimMin<Const<B>, Output = Const<B>>,
{
    let e = expm(&SMatrix::<f64, B, B>::from_fn(get));
    for j in 0..B {
        for i in 0..B {
            put(i, j, e[(i, j)]);
        }
    }
}

/// [`expm`] block by block: `e^M` of a matrix that is block diagonal after a
/// symmetric permutation ([`coupled_blocks`]) is block diagonal with the
/// exponentials of the blocks. Exact, and for the ZOH matrix of the hover
/// model (four channels of 6, 6, 4 and 3 states and inputs) several times
/// cheaper than the full 19 x 19 exponential. Falls back to the full [`expm`]
/// for a single block or blocks larger than 19. A non-finite element makes
/// its own block NaN (see [`expm`]); the other blocks stay exact.
pub fn expm_blockwise<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let blocks = coupled_blocks(&[m]);
    if blocks.len() == 1 || blocks.iter().any(|b| b.len() > 19) {
        return expm(m);
    }
    let mut out = SMatrix::<f64, N, N>::zeros();
    for idx in &blocks {
        let n = idx.len();
        // n <= 19 was checked above, so the fallback arm is never taken
        let get = |i: usize, j: usize| m[(idx[i], idx[j])];
        let mut put = |i: usize, j: usize, v: f64| out[(idx[i], idx[j])] = v;
        with_block_size!(n, expm_block(&get, &mut put), ());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix3, SMatrix};

    fn rel_err<const N: usize>(a: &SMatrix<f64, N, N>, b: &SMatrix<f64, N, N>) -> f64 {
        (a - b).norm() / b.norm()
    }

    #[test]
    fn zero_gives_identity() {
        let z = SMatrix::<f64, 4, 4>::zeros();
        assert_eq!(expm(&z), SMatrix::<f64, 4, 4>::identity());
    }

    /// Diagonal matrices across every Padé branch (norms from 1e-3 to 40):
    /// `e^diag(d) = diag(e^d)`.
    #[test]
    fn diagonal_matches_scalar_exp() {
        for &scale in &[1e-3, 0.1, 0.5, 1.5, 4.0, 40.0] {
            let d = [1.0, -0.3, 0.7, -1.0];
            let m = SMatrix::<f64, 4, 4>::from_diagonal(&nalgebra::Vector4::from(d)) * scale;
            let e = expm(&m);
            for i in 0..4 {
                for j in 0..4 {
                    let want = if i == j { (d[i] * scale).exp() } else { 0.0 };
                    let err = (e[(i, j)] - want).abs() / want.abs().max(1.0);
                    // exp's condition number at x is |x|: e^40 through three
                    // squarings is good to a few times 40 eps, not eps.
                    assert!(
                        err < 1e-13,
                        "scale {scale} ({i},{j}): {} vs {want}",
                        e[(i, j)]
                    );
                }
            }
        }
    }

    /// Nilpotent (strictly upper triangular): the series terminates,
    /// `e^N = I + N + N^2/2`.
    #[test]
    fn nilpotent_series_terminates() {
        for &c in &[1e-2, 1.0, 30.0] {
            let n = Matrix3::new(0.0, 2.0, -1.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0) * c;
            let want = Matrix3::identity() + n + n * n * 0.5;
            let err = rel_err(&expm(&n), &want);
            assert!(err < 1e-13, "c {c}: relative error {err}");
        }
    }

    /// Rotation generator `[[0, -w], [w, 0]]` gives the rotation by `w`,
    /// including several full turns (many squarings).
    #[test]
    fn rotation_generator_gives_rotation() {
        for &w in &[1e-4_f64, 0.2, 1.0, 3.0, 20.0] {
            let g = Matrix2::new(0.0, -w, w, 0.0);
            let want = Matrix2::new(w.cos(), -w.sin(), w.sin(), w.cos());
            let err = (expm(&g) - want).norm();
            assert!(err < 1e-12 * w.max(1.0), "w {w}: error {err}");
        }
    }

    /// Jordan block `lambda I + N`: `e^(lambda) (I + N + N^2/2)` (non-normal,
    /// tests the scaling and squaring branch against a closed form).
    #[test]
    fn jordan_block_closed_form() {
        for &lambda in &[-3.0_f64, 0.5, 6.0] {
            let n = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
            let m = Matrix3::identity() * lambda + n;
            let want = (Matrix3::identity() + n + n * n * 0.5) * lambda.exp();
            let err = rel_err(&expm(&m), &want);
            assert!(err < 1e-13, "lambda {lambda}: relative error {err}");
        }
    }

    #[test]
    fn non_finite_input_gives_nan_not_panic() {
        let mut m = Matrix2::<f64>::zeros();
        m[(0, 1)] = f64::NAN;
        assert!(expm(&m).iter().all(|x| x.is_nan()));
        m[(0, 1)] = f64::INFINITY;
        assert!(expm(&m).iter().all(|x| x.is_nan()));
    }

    /// Block-diagonal after permutation: blockwise and full agree.
    #[test]
    fn blockwise_expm_equals_full() {
        let mut m = SMatrix::<f64, 6, 6>::zeros();
        // block {0, 3, 5}: a rotation plus decay; block {1, 4}: Jordan; {2}: scalar
        m[(0, 3)] = -2.0;
        m[(3, 0)] = 2.0;
        m[(5, 5)] = -0.5;
        m[(5, 0)] = 1.0;
        m[(1, 1)] = 0.3;
        m[(4, 4)] = 0.3;
        m[(1, 4)] = 7.0;
        m[(2, 2)] = -4.0;
        let full = expm(&m);
        let blocks = expm_blockwise(&m);
        assert!((full - blocks).norm() < 1e-13 * full.norm());
        assert_eq!(blocks[(0, 1)], 0.0);
        assert!((blocks[(2, 2)] - (-4.0_f64).exp()).abs() < 1e-16);
    }

    #[test]
    fn blocks_are_connected_components() {
        let mut a = SMatrix::<f64, 5, 5>::identity();
        a[(0, 3)] = 2.0; // 0 - 3
        let mut b = SMatrix::<f64, 5, 5>::zeros();
        b[(4, 1)] = f64::NAN; // NaN couples (stays visible)
        assert_eq!(
            coupled_blocks(&[&a, &b]),
            vec![vec![0, 3], vec![1, 4], vec![2]]
        );
        assert_eq!(
            coupled_blocks(&[&a]),
            vec![vec![0, 3], vec![1], vec![2], vec![4]]
        );
        b[(2, 3)] = 1.0;
        b[(1, 0)] = -1.0;
        assert_eq!(coupled_blocks(&[&a, &b]), vec![vec![0, 1, 2, 3, 4]]);
    }

    #[test]
    fn norm1_is_largest_column_sum() {
        let m = Matrix2::new(1.0, -5.0, -2.0, 1.0);
        assert_eq!(norm1(&m), 6.0);
    }
}
