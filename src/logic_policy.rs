//! The logic policy and the blending module as NSFRs (Sections 2.2.4, 4.2.1): valuations →
//! reasoning → the action distribution of Eq. 2.24,
//!
//!   π(a | s) = Σ_{R ∈ R(a)} exp(w_R · v(R)) / Σ_{a'} Σ_{R ∈ R(a')} exp(w_R · v(R)),
//!
//! over the program's action heads, then summed onto the 18 ALE actions by BlendRL's name rule
//! (blendrl.md §1.5): a head `up_ladder` acts as ALE's UP, the text before the first `_` naming
//! the action (ALE actions no head names get probability 0). The blending program's two heads
//! give β = π(neural_agent) (Eq. 4.1).
//!
//! Differences to BlendRL's code, following the thesis: weights enter only Eq. 2.24 (BlendRL
//! mixes softmax(W) rows inside reasoning and merges logit-clamped heads with a batch-normalised
//! soft-or, §2.5–2.7); the name rule is a prefix test, not substring containment (§9.10).

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;

use crate::config::{Config, WeightSpec};
use crate::error::{check_shape, Error, Result};
use crate::grounding::GroundProgram;
use crate::logic::{Program, ALE_ACTIONS};
use crate::reasoning::Reasoner;
use crate::valuation::ValuationSet;

/// Which of the agent's two programs a module runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The logic actor: heads are actions.
    Policy,
    /// The blending module: heads `neural_agent` and `logic_agent`.
    Blending,
}

/// Outputs of one forward pass over a batch.
#[derive(Debug, Clone)]
pub struct LogicOutput {
    /// Values of all ground atoms after reasoning, [B, G].
    pub atoms: Tensor,
    /// v(R) of each action clause, [B, C_a].
    pub clause_values: Tensor,
    /// π over the program's heads (Eq. 2.24), [B, n_heads].
    pub head_probs: Tensor,
    /// π over the outputs: the 18 ALE actions (policy) or [β, 1 − β] (blending), [B, n_out].
    pub probs: Tensor,
}

/// A logic program with its valuations, reasoner and clause weights.
pub struct LogicModule {
    /// Which program this is.
    pub role: Role,
    /// The checked program.
    pub program: Program,
    /// The program grounded over the layout.
    pub ground: GroundProgram,
    /// Valuations of its extensional predicates (parameter group of learned valuations).
    pub valuations: ValuationSet,
    reasoner: Reasoner,
    weights: Var,
    weight_map: VarMap,
    learnable_weights: bool,
    action_clauses: Vec<usize>,
    head_map: Tensor,
    out_map: Tensor,
    outputs: Vec<String>,
}

/// Name of the clause-weight tensor inside its parameter group.
pub const WEIGHTS: &str = "clause_weights";

impl LogicModule {
    /// Builds the policy or blending module of a config.
    pub fn new(config: &Config, role: Role, device: &Device, dtype: DType) -> Result<LogicModule> {
        let (program, wspec) = match role {
            Role::Policy => (&config.policy, &config.spec.clause_weights.policy),
            Role::Blending => (&config.blending, &config.spec.clause_weights.blending),
        };
        let ground = GroundProgram::new(program, &config.layout);
        let valuations = ValuationSet::new(config, &ground, device, dtype)?;
        let r = &config.spec.reasoning;
        let reasoner = Reasoner::new(&ground, r.tnorm, r.tconorm(&config.file)?, r.steps, device)?;
        Self::assemble(role, program.clone(), ground, valuations, reasoner, wspec, device, dtype)
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        role: Role,
        program: Program,
        ground: GroundProgram,
        valuations: ValuationSet,
        reasoner: Reasoner,
        wspec: &WeightSpec,
        device: &Device,
        dtype: DType,
    ) -> Result<LogicModule> {
        let heads = &program.heads;
        let head_pred = |name: &str| program.predicates.iter().position(|p| p.name == name);
        let action_clauses: Vec<usize> = program
            .clauses
            .iter()
            .enumerate()
            .filter(|(_, c)| heads.iter().any(|h| head_pred(h) == Some(c.head.predicate)))
            .map(|(i, _)| i)
            .collect();
        let outputs: Vec<String> = match role {
            Role::Policy => ALE_ACTIONS.iter().map(|s| s.to_string()).collect(),
            Role::Blending => vec!["neural_agent".into(), "logic_agent".into()],
        };
        let n = action_clauses.len();
        let mut head_map = vec![0f32; n * heads.len()];
        let mut out_map = vec![0f32; n * outputs.len()];
        for (row, &c) in action_clauses.iter().enumerate() {
            let head = &program.predicates[program.clauses[c].head.predicate].name;
            let h = heads.iter().position(|x| x == head).unwrap_or(0);
            head_map[row * heads.len() + h] = 1.0;
            let out = match role {
                Role::Policy => action_of(head),
                Role::Blending => outputs.iter().position(|o| o == head),
            }
            .ok_or_else(|| Error::Invalid(format!("head '{head}' names no output")))?;
            out_map[row * outputs.len() + out] = 1.0;
        }
        let head_map = Tensor::from_slice(&head_map, (n, heads.len()), device)?.to_dtype(dtype)?;
        let out_map = Tensor::from_slice(&out_map, (n, outputs.len()), device)?.to_dtype(dtype)?;
        let init: Vec<f64> = action_clauses.iter().map(|&c| program.clauses[c].weight.unwrap_or(wspec.init)).collect();
        let weight_map = VarMap::new();
        let weights = Var::from_tensor(&Tensor::from_slice(&init, n, device)?.to_dtype(dtype)?)?;
        weight_map.data().lock().map_err(|_| Error::Invalid("parameter map poisoned".into()))?.insert(WEIGHTS.to_string(), weights.clone());
        Ok(LogicModule {
            role,
            program,
            ground,
            valuations,
            reasoner,
            weights,
            weight_map,
            learnable_weights: wspec.learnable,
            action_clauses,
            head_map,
            out_map,
            outputs,
        })
    }

    /// Runs valuations, reasoning and Eq. 2.24 on a batch of states [B, E, D].
    pub fn forward(&self, state: &Tensor) -> Result<LogicOutput> {
        let ext = self.valuations.forward(state)?; // [B, G_e]
        self.forward_from_atoms(&ext)
    }

    /// Reasoning and Eq. 2.24 from given extensional atom values [B, G_e].
    pub fn forward_from_atoms(&self, ext: &Tensor) -> Result<LogicOutput> {
        let reasoned = self.reasoner.forward(ext)?;
        let cols: Vec<&Tensor> = self.action_clauses.iter().map(|&c| &reasoned.clauses[c]).collect();
        let clause_values = Tensor::cat(&cols, 1)?; // [B, C_a]
        check_shape("clause values", &clause_values, &[None, Some(self.action_clauses.len())])?;
        let logits = clause_values.broadcast_mul(self.weights.as_tensor())?; // w_R · v(R)
        let p = candle_nn::ops::softmax(&logits, 1)?; // [B, C_a]
        let head_probs = p.matmul(&self.head_map)?; // [B, n_heads]
        let probs = p.matmul(&self.out_map)?; // [B, n_out]
        Ok(LogicOutput { atoms: reasoned.atoms, clause_values, head_probs, probs })
    }

    /// Current clause weights w_R of the action clauses, in clause order.
    pub fn clause_weights(&self) -> Result<Vec<f32>> {
        Ok(self.weights.as_tensor().to_dtype(DType::F32)?.to_vec1()?)
    }

    /// Texts of the action clauses (labels for weights), in clause order.
    pub fn clause_texts(&self) -> Vec<String> {
        self.action_clauses.iter().map(|&c| self.program.clause_text(c)).collect()
    }

    /// Names of the outputs: ALE actions (policy) or `neural_agent`, `logic_agent` (blending).
    pub fn outputs(&self) -> &[String] {
        &self.outputs
    }

    /// The parameters PPO may train, in a fixed order (by name): learned valuations, and the
    /// weights when learnable.
    pub fn trainable_vars(&self) -> Vec<Var> {
        let mut vars = sorted_vars(self.valuations.varmap());
        vars.extend(self.trainable_weights());
        vars
    }

    /// The clause weights when they are learnable.
    pub fn trainable_weights(&self) -> Option<Var> {
        self.learnable_weights.then(|| self.weights.clone())
    }

    /// The parameter groups of this module, by name: `valuations` and `weights`.
    pub fn groups(&self) -> [(&'static str, &VarMap); 2] {
        [("valuations", self.valuations.varmap()), ("weights", &self.weight_map)]
    }
}

/// The variables of a parameter group ordered by name, so that optimizer state and summation
/// orders are the same in every process (a `VarMap` is a hash map).
pub fn sorted_vars(map: &VarMap) -> Vec<Var> {
    match map.data().lock() {
        Ok(data) => {
            let mut entries: Vec<(&String, &Var)> = data.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            entries.into_iter().map(|(_, v)| v.clone()).collect()
        }
        Err(_) => Vec::new(),
    }
}

/// The ALE action a policy head stands for: its name up to the first `_`.
pub fn action_of(head: &str) -> Option<usize> {
    let prefix = head.split('_').next().unwrap_or(head);
    ALE_ACTIONS.iter().position(|a| *a == prefix)
}
