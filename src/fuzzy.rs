//! Fuzzy connectives of differentiable reasoning (Section 2.2.4, Eq. 2.22–2.23): t-norms for
//! conjunction over a clause body and t-conorms for disjunction over groundings and clauses.
//!
//! The log-sum-exp t-conorm follows the thesis' element-wise normalisation
//! S = max(1, γ·log Σ exp(x/γ)) (Eq. 2.23), so each sample is normalised on its own; BlendRL
//! divides by the maximum over the whole batch instead (blendrl.md §2.3, §9.6).

use candle_core::{Result, Tensor, D};
use serde::{Deserialize, Serialize};

/// Fuzzy conjunction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TNorm {
    /// T(a, b) = a·b (NSFR's and the thesis' choice).
    #[default]
    Product,
    /// T(a, b) = min(a, b).
    Godel,
    /// T(a, b) = max(0, a + b − 1).
    Lukasiewicz,
}

/// Fuzzy disjunction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TConorm {
    /// S(a, b) = a + b − a·b.
    ProbSum,
    /// S(a, b) = max(a, b).
    Max,
    /// Smooth maximum of Eq. 2.22 with the per-element normalisation of Eq. 2.23.
    LogSumExp {
        /// Smoothing γ > 0; smaller is closer to the maximum.
        gamma: f64,
    },
}

impl Default for TConorm {
    fn default() -> Self {
        TConorm::LogSumExp { gamma: 0.01 }
    }
}

impl TNorm {
    /// Conjunction over the last dimension: [..., L] → [...].
    pub fn reduce_last(&self, x: &Tensor) -> Result<Tensor> {
        let l = x.dim(D::Minus1)?;
        let mut acc = x.narrow(D::Minus1, 0, 1)?;
        for i in 1..l {
            let b = x.narrow(D::Minus1, i, 1)?;
            acc = match self {
                TNorm::Product => (acc * b)?,
                TNorm::Godel => acc.minimum(&b)?,
                TNorm::Lukasiewicz => ((acc + b)? - 1.0)?.relu()?,
            };
        }
        acc.squeeze(D::Minus1)
    }
}

impl TConorm {
    /// Disjunction over dimension `dim`, which is removed.
    pub fn reduce(&self, x: &Tensor, dim: usize) -> Result<Tensor> {
        match self {
            TConorm::Max => x.max(dim),
            TConorm::ProbSum => {
                let not = x.affine(-1.0, 1.0)?; // 1 − x
                let n = x.dim(dim)?;
                let mut acc = not.narrow(dim, 0, 1)?;
                for i in 1..n {
                    acc = (acc * not.narrow(dim, i, 1)?)?;
                }
                acc.squeeze(dim)?.affine(-1.0, 1.0)
            }
            TConorm::LogSumExp { gamma } => {
                // y = γ·log Σ exp(x/γ); LSE = y / max(1, y)   (Eq. 2.22, 2.23)
                let y = (x / *gamma)?.log_sum_exp(dim)?.affine(*gamma, 0.0)?;
                let s = y.maximum(1.0)?;
                y / s
            }
        }
    }

    /// A value that does not change the disjunction, used to pad ragged groups.
    pub fn neutral(&self) -> f64 {
        match self {
            TConorm::ProbSum => 0.0,
            TConorm::Max | TConorm::LogSumExp { .. } => -1e30,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn t(v: &[f64], shape: &[usize]) -> Tensor {
        Tensor::from_slice(v, shape, &Device::Cpu).unwrap()
    }

    #[test]
    fn log_sum_exp_matches_hand_computed_values() {
        let lse = TConorm::LogSumExp { gamma: 0.01 };
        // One element: γ·log exp(x/γ) = x.
        let y = lse.reduce(&t(&[0.7], &[1, 1]), 1).unwrap().to_vec1::<f64>().unwrap();
        assert!((y[0] - 0.7).abs() < 1e-12);
        // Two zeros: γ·ln 2 = 0.01·0.693147 = 0.00693147.
        let y = lse.reduce(&t(&[0.0, 0.0], &[1, 2]), 1).unwrap().to_vec1::<f64>().unwrap();
        assert!((y[0] - 0.01 * 2f64.ln()).abs() < 1e-12);
        // [0.9, 0.5]: 0.9 + 0.01·ln(1 + e^{-40}) = 0.9 (to 1e-17).
        let y = lse.reduce(&t(&[0.9, 0.5], &[1, 2]), 1).unwrap().to_vec1::<f64>().unwrap();
        assert!((y[0] - 0.9).abs() < 1e-12);
        // [1, 1]: y = 1 + 0.01·ln 2 > 1, so S = y and LSE = 1 exactly (Eq. 2.23).
        let y = lse.reduce(&t(&[1.0, 1.0], &[1, 2]), 1).unwrap().to_vec1::<f64>().unwrap();
        assert!((y[0] - 1.0).abs() < 1e-12);
        // γ = 0.5, [0.2, 0.4]: 0.5·ln(e^0.4 + e^0.8) = 0.5·ln(1.491825 + 2.225541) = 0.656508.
        let lse = TConorm::LogSumExp { gamma: 0.5 };
        let y = lse.reduce(&t(&[0.2, 0.4], &[1, 2]), 1).unwrap().to_vec1::<f64>().unwrap();
        assert!((y[0] - 0.5 * (0.4f64.exp() + 0.8f64.exp()).ln()).abs() < 1e-12);
        assert!((y[0] - 0.656508).abs() < 1e-6);
    }

    #[test]
    fn normalisation_is_per_sample() {
        // Row 0 exceeds 1 and is normalised; row 1 must be unaffected (unlike BlendRL §2.3).
        let lse = TConorm::LogSumExp { gamma: 0.01 };
        let y = lse.reduce(&t(&[1.0, 1.0, 0.3, 0.0], &[2, 2]), 1).unwrap();
        let y = y.to_vec1::<f64>().unwrap();
        assert!((y[0] - 1.0).abs() < 1e-12);
        assert!((y[1] - 0.3).abs() < 1e-12);
    }

    #[test]
    fn other_connectives() {
        let x = t(&[0.5, 0.5, 0.2, 0.9], &[2, 2]);
        let p = TConorm::ProbSum.reduce(&x, 1).unwrap().to_vec1::<f64>().unwrap();
        assert!((p[0] - 0.75).abs() < 1e-12 && (p[1] - 0.92).abs() < 1e-12);
        let m = TConorm::Max.reduce(&x, 1).unwrap().to_vec1::<f64>().unwrap();
        assert_eq!(m, vec![0.5, 0.9]);
        let a = TNorm::Product.reduce_last(&x).unwrap().to_vec1::<f64>().unwrap();
        assert!((a[0] - 0.25).abs() < 1e-12 && (a[1] - 0.18).abs() < 1e-12);
        let g = TNorm::Godel.reduce_last(&x).unwrap().to_vec1::<f64>().unwrap();
        assert_eq!(g, vec![0.5, 0.2]);
        let l = TNorm::Lukasiewicz.reduce_last(&x).unwrap().to_vec1::<f64>().unwrap();
        assert!((l[0] - 0.0).abs() < 1e-12 && (l[1] - 0.1).abs() < 1e-12);
    }
}
