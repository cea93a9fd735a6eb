//! Differentiable forward reasoning (Section 2.2.4, Eq. 2.21–2.23), NSFR-style.
//!
//! The reasoner takes the truth values of all extensional ground atoms, [B, G_e], and returns
//! the values of all atoms after T forward-chaining steps together with each clause's value
//! v(R): per head grounding, the t-conorm over substitutions of the t-norm over the body.
//! Intensional atoms start at 0 and are updated as R_{t+1} = S(R_t, r(R_t)), where r takes the
//! t-conorm over all clauses with that head. It knows nothing of objects, games or PPO, so the
//! same reasoner serves the logic actor and the blender.
//!
//! Difference to BlendRL's code (blendrl.md §2): clause weights are not mixed inside reasoning
//! (BlendRL's softmax over W rows); following the thesis they enter only the action
//! distribution of Eq. 2.24 (see `logic_policy`). The log-sum-exp is normalised per sample
//! (Eq. 2.23), so one sample's result never depends on another's (BlendRL §9.6). Padding is
//! with the t-conorm's neutral element, so unequal substitution counts do not raise the floor.

use candle_core::{DType, Device, Tensor};

use crate::error::{check_shape, Result};
use crate::fuzzy::{TConorm, TNorm};
use crate::grounding::GroundProgram;

/// The result of reasoning over a batch.
#[derive(Debug, Clone)]
pub struct Reasoned {
    /// Values of all ground atoms after T steps, [B, G].
    pub atoms: Tensor,
    /// Value v(R) of each clause in the last step, one tensor [B, H_c] per clause.
    pub clauses: Vec<Tensor>,
}

/// Forward-chaining reasoner over a grounded program.
#[derive(Debug, Clone)]
pub struct Reasoner {
    tnorm: TNorm,
    tconorm: TConorm,
    steps: usize,
    num_extensional: usize,
    num_intensional: usize,
    /// Per clause: (body index [H·S·L], H, S, L).
    bodies: Vec<(Tensor, usize, usize, usize)>,
    /// Gather from [all clause outputs, neutral, false] into [G_i, M] (flattened), and M.
    head_gather: Tensor,
    head_width: usize,
}

impl Reasoner {
    /// Builds the index tensors of a grounded program on `device`.
    pub fn new(
        ground: &GroundProgram,
        tnorm: TNorm,
        tconorm: TConorm,
        steps: usize,
        device: &Device,
    ) -> Result<Reasoner> {
        let num_intensional = ground.num_atoms - ground.num_extensional;
        let mut bodies = Vec::with_capacity(ground.clauses.len());
        let mut producers: Vec<Vec<u32>> = vec![Vec::new(); num_intensional];
        let mut column = 0u32;
        for c in &ground.clauses {
            let h = c.head_atoms.len();
            let idx = Tensor::from_slice(&c.body_index, c.body_index.len(), device)?;
            bodies.push((idx, h, c.substitutions, c.body_len));
            for &g in &c.head_atoms {
                producers[g - ground.num_extensional].push(column);
                column += 1;
            }
        }
        let neutral = column;
        let zero = column + 1;
        let width = producers.iter().map(Vec::len).max().unwrap_or(1).max(1);
        let mut gather = Vec::with_capacity(num_intensional * width);
        for p in &producers {
            if p.is_empty() {
                gather.push(zero);
                gather.extend(std::iter::repeat_n(neutral, width - 1));
            } else {
                gather.extend(p);
                gather.extend(std::iter::repeat_n(neutral, width - p.len()));
            }
        }
        let head_gather = Tensor::from_slice(&gather, gather.len(), device)?;
        Ok(Reasoner {
            tnorm,
            tconorm,
            steps,
            num_extensional: ground.num_extensional,
            num_intensional,
            bodies,
            head_gather,
            head_width: width,
        })
    }

    /// Runs T steps from the extensional values `ext` [B, G_e].
    pub fn forward(&self, ext: &Tensor) -> Result<Reasoned> {
        check_shape("reasoning input", ext, &[None, Some(self.num_extensional)])?;
        let (b, _) = ext.dims2()?;
        let mut int = Tensor::zeros((b, self.num_intensional), ext.dtype(), ext.device())?; // [B, G_i]
        let mut clauses = Vec::new();
        for _ in 0..self.steps {
            let atoms = Tensor::cat(&[ext, &int], 1)?.contiguous()?; // [B, G]
            clauses = self.clause_values(&atoms)?;
            let heads = self.heads(&clauses, b, ext.dtype(), ext.device())?; // [B, G_i]
            let stacked = Tensor::stack(&[&int, &heads], 2)?; // [B, G_i, 2]
            int = self.tconorm.reduce(&stacked, 2)?;
        }
        let atoms = Tensor::cat(&[ext, &int], 1)?;
        Ok(Reasoned { atoms, clauses })
    }

    /// v(R) of every clause for atom values `atoms` [B, G]: one [B, H_c] per clause.
    fn clause_values(&self, atoms: &Tensor) -> Result<Vec<Tensor>> {
        let b = atoms.dim(0)?;
        let mut out = Vec::with_capacity(self.bodies.len());
        for (idx, h, s, l) in &self.bodies {
            if *s == 0 {
                // No substitution (an empty domain): the clause is false.
                out.push(Tensor::zeros((b, *h), atoms.dtype(), atoms.device())?);
                continue;
            }
            let body = atoms.index_select(idx, 1)?.reshape((b, *h, *s, *l))?; // [B, H, S, L]
            let conj = self.tnorm.reduce_last(&body)?; // [B, H, S]
            out.push(self.tconorm.reduce(&conj, 2)?); // [B, H]
        }
        Ok(out)
    }

    /// Disjunction over the clauses of each intensional atom: [B, G_i].
    fn heads(&self, clauses: &[Tensor], b: usize, dtype: DType, device: &Device) -> Result<Tensor> {
        let neutral = Tensor::full(self.tconorm.neutral(), (b, 1), device)?.to_dtype(dtype)?;
        let zero = Tensor::zeros((b, 1), dtype, device)?;
        let mut cols: Vec<&Tensor> = clauses.iter().collect();
        cols.push(&neutral);
        cols.push(&zero);
        let all = Tensor::cat(&cols, 1)?.contiguous()?; // [B, ΣH_c + 2]
        let g = all.index_select(&self.head_gather, 1)?; // [B, G_i·M]
        let g = g.reshape((b, self.num_intensional, self.head_width))?; // [B, G_i, M]
        Ok(self.tconorm.reduce(&g, 2)?)
    }
}
