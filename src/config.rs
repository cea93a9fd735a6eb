//! Game configuration (one YAML file per game): the object layout, the policy and blending
//! programs, which valuation grounds each extensional predicate (Sections 4.2.1–4.2.3), and the
//! settings of reasoning, clause weights and the concept aligner.
//!
//! Parsing is strict: unknown fields, wrong types and missing files are errors naming the file
//! and the field. All YAML goes through [`parse_yaml`], so replacing the deprecated `serde_yaml`
//! is a one-line change.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::fuzzy::{TConorm, TNorm};
use crate::layout::{CategorySpec, ObjectLayout};
use crate::logic::{self, Program, ProgramKind, ALE_ACTIONS};
use crate::ppo::PpoSpec;
use crate::train::StageSpec;
use crate::proxy::ProxiesSpec;
use crate::valuation::{ValuationKind, KNOWN_EXACT, KNOWN_HANDCRAFTED};

/// Parses a YAML document into `T`, naming the file, the field path and the position on error.
/// This is the only place that calls the YAML library.
pub fn parse_yaml<T: DeserializeOwned>(file: &str, text: &str) -> Result<T> {
    let de = serde_yaml::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        let message = if path.is_empty() || path == "." {
            inner
        } else {
            // serde_yaml may repeat (part of) the path at the front of its message.
            let rest = match inner.split_once(": ") {
                Some((head, tail)) if path.starts_with(head) => tail,
                _ => &inner,
            };
            format!("field `{path}`: {rest}")
        };
        Error::Yaml { file: file.to_string(), message }
    })
}

/// Serialises a value as YAML (the resolved config saved with runs and checkpoints).
pub fn to_yaml<T: Serialize>(value: &T) -> Result<String> {
    serde_yaml::to_string(value).map_err(|e| Error::Invalid(format!("cannot write YAML: {e}")))
}

/// Size of the scene in points (the screen: 160×210 for both games).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Width W of Eq. 4.5.
    pub width: f64,
    /// Height H of Eq. 4.5.
    pub height: f64,
}

impl Default for Scene {
    fn default() -> Self {
        Scene { width: 160.0, height: 210.0 }
    }
}

/// The two logic programs of the agent (Fig. 4.3), as paths relative to the config file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgramsSpec {
    /// The policy program of the logic actor.
    pub policy: String,
    /// The blending program of the blending module.
    pub blending: String,
}

/// Architecture of a learned valuation f_ψ (Table 5.3: 2-64-32-1, ReLU, sigmoid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpSpec {
    /// Hidden layer widths.
    #[serde(default = "default_hidden")]
    pub hidden: Vec<usize>,
}

fn default_hidden() -> Vec<usize> {
    vec![64, 32]
}

impl Default for MlpSpec {
    fn default() -> Self {
        MlpSpec { hidden: default_hidden() }
    }
}

/// Settings of differentiable forward reasoning (Section 2.2.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReasoningSpec {
    /// Smoothing γ of the log-sum-exp soft-or (Eq. 2.22); the thesis uses 0.01.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Number of forward-chaining steps T.
    #[serde(default = "default_steps")]
    pub steps: usize,
    /// Conjunction over clause bodies.
    #[serde(default)]
    pub tnorm: TNorm,
    /// Disjunction over groundings and clauses: `logsumexp` (uses `gamma`), `max` or `prob_sum`.
    #[serde(default = "default_tconorm_name")]
    pub tconorm: String,
}

fn default_gamma() -> f64 {
    0.01
}
fn default_steps() -> usize {
    2
}
fn default_tconorm_name() -> String {
    "logsumexp".into()
}

impl Default for ReasoningSpec {
    fn default() -> Self {
        ReasoningSpec {
            gamma: default_gamma(),
            steps: default_steps(),
            tnorm: TNorm::Product,
            tconorm: default_tconorm_name(),
        }
    }
}

impl ReasoningSpec {
    /// The t-conorm named by `tconorm`.
    pub fn tconorm(&self, file: &str) -> Result<TConorm> {
        match self.tconorm.as_str() {
            "logsumexp" => Ok(TConorm::LogSumExp { gamma: self.gamma }),
            "max" => Ok(TConorm::Max),
            "prob_sum" => Ok(TConorm::ProbSum),
            other => Err(Error::config(
                file,
                "reasoning.tconorm",
                format!("unknown t-conorm '{other}'; expected logsumexp, max or prob_sum"),
            )),
        }
    }
}

/// Clause weights w_R of one program (Eq. 2.24).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightSpec {
    /// Initial weight of clauses whose rule file gives none (`w :: head :- body`).
    #[serde(default = "default_weight")]
    pub init: f64,
    /// Whether PPO trains the weights.
    #[serde(default)]
    pub learnable: bool,
}

fn default_weight() -> f64 {
    10.0
}

impl Default for WeightSpec {
    fn default() -> Self {
        WeightSpec { init: default_weight(), learnable: false }
    }
}

/// Clause weights of both programs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ClauseWeightsSpec {
    /// Weights of the policy program (fixed in stage 1, Section 5.1.3).
    #[serde(default)]
    pub policy: WeightSpec,
    /// Weights of the blending program.
    #[serde(default = "learnable_weights")]
    pub blending: WeightSpec,
}

fn learnable_weights() -> WeightSpec {
    WeightSpec { init: default_weight(), learnable: true }
}

/// Settings of the concept aligner (Section 4.2.3, Eq. 4.7–4.9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlignerSpec {
    /// K of the K×K offset grid (odd, so that the zero offset is on it); 49 in the thesis.
    #[serde(default = "default_grid")]
    pub grid: usize,
    /// Concept alignment coefficient c_CA.
    #[serde(default = "default_c_ca")]
    pub c_ca: f64,
    /// Attenuation γ_CA ∈ [0, 1] of Eq. 4.9.
    #[serde(default = "default_gamma_ca")]
    pub gamma_ca: f64,
    /// The proxies g^p: a folder (relative to the config file) holding one proxy grid
    /// `<predicate>.json` per learned predicate, or a map from predicate to
    /// `{primitive: NAME, …}` or `{file: PATH}` (see [`crate::proxy`]); without it the aligner
    /// is off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proxies: Option<ProxiesSpec>,
    /// Adam steps fitting the learned valuations to their proxies alone before RL starts
    /// (0, the thesis: none). Not part of Eq. 4.9: a warm start for short runs.
    #[serde(default)]
    pub warmup_steps: usize,
    /// Learning rate of the warm-up fit.
    #[serde(default = "default_warmup_lr")]
    pub warmup_lr: f64,
}

fn default_warmup_lr() -> f64 {
    1e-3
}

fn default_grid() -> usize {
    49
}
fn default_c_ca() -> f64 {
    0.3
}
fn default_gamma_ca() -> f64 {
    1.0
}

impl Default for AlignerSpec {
    fn default() -> Self {
        AlignerSpec {
            grid: default_grid(),
            c_ca: default_c_ca(),
            gamma_ca: default_gamma_ca(),
            proxies: None,
            warmup_steps: 0,
            warmup_lr: default_warmup_lr(),
        }
    }
}

/// The YAML schema of a game config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GameConfig {
    /// Game name (`kangaroo` or `seaquest`).
    pub game: String,
    /// Scene size used to normalise offsets (Eq. 4.5).
    #[serde(default)]
    pub scene: Scene,
    /// Object categories in OCAtari's slot order; rows of the state tensor follow it.
    pub objects: Vec<CategorySpec>,
    /// The policy and blending programs.
    pub programs: ProgramsSpec,
    /// Valuation of each extensional predicate: `learned`, `handcrafted`, `exact` or
    /// `{proxy: FILE}`. Predicates not listed default to `exact` when an exact valuation exists.
    #[serde(default)]
    pub valuations: BTreeMap<String, ValuationKind>,
    /// Architecture of learned valuations.
    #[serde(default)]
    pub valuation_mlp: MlpSpec,
    /// Reasoning settings.
    #[serde(default)]
    pub reasoning: ReasoningSpec,
    /// Clause weights of both programs.
    #[serde(default)]
    pub clause_weights: ClauseWeightsSpec,
    /// Concept aligner settings.
    #[serde(default)]
    pub aligner: AlignerSpec,
    /// PPO settings (Section 5.1.2; blendrl.md §6 where the thesis is silent).
    #[serde(default)]
    pub ppo: PpoSpec,
    /// The first training stage (Section 5.1.3): the logic policy alone.
    #[serde(default = "StageSpec::stage1")]
    pub stage1: StageSpec,
    /// The second training stage: the neural policy and the blender.
    #[serde(default = "StageSpec::stage2")]
    pub stage2: StageSpec,
}

/// Where a config's relative paths are resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// A config file on disk; paths are relative to its folder.
    Dir(PathBuf),
    /// A config compiled into the binary; paths are looked up in [`BUILTIN_FILES`].
    Builtin,
}

/// The shipped configs and rule sets, compiled in so the program works from any folder.
pub const BUILTIN_FILES: &[(&str, &str)] = &[
    ("kangaroo.yaml", include_str!("../configs/kangaroo.yaml")),
    ("seaquest.yaml", include_str!("../configs/seaquest.yaml")),
    ("rules/kangaroo/thesis/policy.lp", include_str!("../configs/rules/kangaroo/thesis/policy.lp")),
    ("rules/kangaroo/thesis/blending.lp", include_str!("../configs/rules/kangaroo/thesis/blending.lp")),
    ("rules/kangaroo/blendrl/policy.lp", include_str!("../configs/rules/kangaroo/blendrl/policy.lp")),
    ("rules/kangaroo/blendrl/blending.lp", include_str!("../configs/rules/kangaroo/blendrl/blending.lp")),
    ("rules/seaquest/thesis/policy.lp", include_str!("../configs/rules/seaquest/thesis/policy.lp")),
    ("rules/seaquest/thesis/blending.lp", include_str!("../configs/rules/seaquest/thesis/blending.lp")),
    ("rules/seaquest/blendrl/policy.lp", include_str!("../configs/rules/seaquest/blendrl/policy.lp")),
    ("rules/seaquest/blendrl/blending.lp", include_str!("../configs/rules/seaquest/blendrl/blending.lp")),
];

/// A loaded, checked configuration: the YAML plus everything derived from it.
#[derive(Debug, Clone)]
pub struct Config {
    /// Label of the config file (its path, or `builtin:NAME`).
    pub file: String,
    /// Where relative paths resolve.
    pub origin: Origin,
    /// The YAML as parsed.
    pub spec: GameConfig,
    /// The object layout.
    pub layout: ObjectLayout,
    /// The checked policy program.
    pub policy: Program,
    /// The checked blending program.
    pub blending: Program,
}

impl Config {
    /// Loads and checks a config file from disk.
    pub fn load(path: impl AsRef<Path>) -> Result<Config> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_yaml(&path.display().to_string(), &text, Origin::Dir(dir))
    }

    /// Loads one of the configs compiled into the binary (`kangaroo` or `seaquest`).
    pub fn builtin(name: &str) -> Result<Config> {
        let file = format!("{name}.yaml");
        let text = builtin_file(&file).ok_or_else(|| {
            Error::Invalid(format!("no built-in config '{name}'; built-in configs: kangaroo, seaquest"))
        })?;
        Self::from_yaml(&format!("builtin:{file}"), text, Origin::Builtin)
    }

    /// Loads a config given by path, or by built-in name when no such file exists.
    pub fn load_or_builtin(name_or_path: &str) -> Result<Config> {
        Self::load_with_overrides(name_or_path, &[])
    }

    /// Loads a config by path or built-in name, after applying `--set key=value` overrides
    /// (dotted keys into the YAML, values in YAML syntax: `stage1.total_steps=100000`).
    pub fn load_with_overrides(name_or_path: &str, overrides: &[String]) -> Result<Config> {
        let path = Path::new(name_or_path);
        let (file, text, origin) = if path.exists() || name_or_path.contains('/') || name_or_path.ends_with(".yaml") {
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            (path.display().to_string(), text, Origin::Dir(dir))
        } else {
            let rel = format!("{name_or_path}.yaml");
            let text = builtin_file(&rel).ok_or_else(|| {
                Error::Invalid(format!("no built-in config '{name_or_path}'; built-in configs: kangaroo, seaquest"))
            })?;
            (format!("builtin:{rel}"), text.to_string(), Origin::Builtin)
        };
        let text = if overrides.is_empty() { text } else { apply_overrides(&file, &text, overrides)? };
        Self::from_yaml(&file, &text, origin)
    }

    /// Parses and checks a config from YAML text.
    pub fn from_yaml(file: &str, text: &str, origin: Origin) -> Result<Config> {
        let spec: GameConfig = parse_yaml(file, text)?;
        Self::from_spec(file, spec, origin)
    }

    /// Checks a parsed config and loads its programs.
    pub fn from_spec(file: &str, spec: GameConfig, origin: Origin) -> Result<Config> {
        let layout = ObjectLayout::new(&spec.objects).map_err(|m| {
            let (field, message) = m.split_once(": ").unwrap_or(("objects", &m));
            Error::config(file, field, message)
        })?;
        if spec.scene.width <= 0.0 || spec.scene.height <= 0.0 {
            return Err(Error::config(file, "scene", "width and height must be positive"));
        }
        if spec.reasoning.steps == 0 {
            return Err(Error::config(file, "reasoning.steps", "must be at least 1"));
        }
        if spec.reasoning.gamma <= 0.0 {
            return Err(Error::config(file, "reasoning.gamma", "must be positive (the thesis uses 0.01)"));
        }
        spec.reasoning.tconorm(file)?;
        if spec.aligner.grid < 3 || spec.aligner.grid.is_multiple_of(2) {
            return Err(Error::config(
                file,
                "aligner.grid",
                format!("K = {} must be odd and at least 3, so that the zero offset is on the grid (Eq. 4.7)", spec.aligner.grid),
            ));
        }
        if !(0.0..=1.0).contains(&spec.aligner.gamma_ca) {
            return Err(Error::config(file, "aligner.gamma_ca", "must lie in [0, 1] (Eq. 4.9)"));
        }
        if spec.aligner.warmup_lr.is_nan() || spec.aligner.warmup_lr <= 0.0 {
            return Err(Error::config(file, "aligner.warmup_lr", "must be positive"));
        }
        if spec.aligner.c_ca < 0.0 {
            return Err(Error::config(file, "aligner.c_ca", "must be non-negative"));
        }
        if spec.valuation_mlp.hidden.contains(&0) {
            return Err(Error::config(file, "valuation_mlp.hidden", "layer widths must be positive"));
        }
        spec.ppo.check(file)?;
        spec.stage1.check(file, "stage1")?;
        spec.stage2.check(file, "stage2")?;
        let env = layout.type_env();
        let policy_kind = ProgramKind::Policy { actions: ALE_ACTIONS.iter().map(|s| s.to_string()).collect() };
        let (pfile, ptext) = read_relative(file, &origin, "programs.policy", &spec.programs.policy)?;
        let policy = logic::load_program(&pfile, &ptext, &env, &policy_kind)?;
        let (bfile, btext) = read_relative(file, &origin, "programs.blending", &spec.programs.blending)?;
        let blending = logic::load_program(&bfile, &btext, &env, &ProgramKind::Blending)?;
        let config = Config { file: file.to_string(), origin, spec, layout, policy, blending };
        config.check_valuations()?;
        crate::proxy::check_proxies(&config)?;
        Ok(config)
    }

    /// Replaces a program by another rule file (e.g. for `logic check PROGRAM`), checked against
    /// this config's layout. The program's kind is taken from its heads.
    pub fn load_program_file(&self, path: &Path) -> Result<Program> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let label = path.display().to_string();
        let env = self.layout.type_env();
        let ast = logic::parse_program(&label, &text)?;
        let blending = ast.clauses.iter().any(|c| c.head.predicate == "neural_agent" || c.head.predicate == "logic_agent");
        let kind = if blending {
            ProgramKind::Blending
        } else {
            ProgramKind::Policy { actions: ALE_ACTIONS.iter().map(|s| s.to_string()).collect() }
        };
        Ok(logic::check_program(&ast, &env, &kind)?)
    }

    /// The valuation kind of an extensional predicate: the config's choice, else `exact` when
    /// an exact valuation exists.
    pub fn valuation_kind(&self, predicate: &str) -> Result<ValuationKind> {
        if let Some(kind) = self.spec.valuations.get(predicate) {
            return Ok(kind.clone());
        }
        if crate::valuation::is_exact(predicate) {
            return Ok(ValuationKind::Exact);
        }
        Err(Error::config(
            &self.file,
            format!("valuations.{predicate}"),
            "no valuation given for this extensional predicate; write learned, handcrafted or {proxy: FILE}",
        ))
    }

    fn check_valuations(&self) -> Result<()> {
        for program in [&self.policy, &self.blending] {
            for p in program.extensional() {
                let kind = self.valuation_kind(&p.name)?;
                crate::valuation::check_kind(&self.file, p, &kind)?;
            }
        }
        for name in self.spec.valuations.keys() {
            let used = [&self.policy, &self.blending]
                .iter()
                .any(|p| p.extensional().any(|q| &q.name == name));
            let known = KNOWN_HANDCRAFTED.contains(&name.as_str()) || KNOWN_EXACT.contains(&name.as_str());
            if !used && !known {
                return Err(Error::config(
                    &self.file,
                    format!("valuations.{name}"),
                    "no program uses this predicate and no built-in valuation has this name (a typo?)",
                ));
            }
        }
        Ok(())
    }

    /// Resolves a path relative to the config (for proxies and other side files).
    pub fn read_relative(&self, field: &str, rel: &str) -> Result<(String, String)> {
        read_relative(&self.file, &self.origin, field, rel)
    }

    /// The settings of training stage `n` (1 or 2).
    pub fn stage(&self, n: u8) -> Result<&StageSpec> {
        match n {
            1 => Ok(&self.spec.stage1),
            2 => Ok(&self.spec.stage2),
            s => Err(Error::Invalid(format!("stage {s} does not exist; stages are 1 and 2"))),
        }
    }

    /// The game of this config.
    pub fn game(&self) -> Result<crate::objects::Game> {
        crate::objects::Game::from_name(&self.spec.game)
            .ok_or_else(|| Error::config(&self.file, "game", format!("unknown game '{}'; expected kangaroo or seaquest", self.spec.game)))
    }

    /// The config as YAML (saved beside runs and inside checkpoints).
    pub fn to_yaml(&self) -> Result<String> {
        to_yaml(&self.spec)
    }
}

/// Applies `key.path=value` overrides to a YAML document; returns the new document.
pub fn apply_overrides(file: &str, text: &str, overrides: &[String]) -> Result<String> {
    let bad = |o: &str, m: &str| Error::config(file, o.split('=').next().unwrap_or(o), format!("--set {o}: {m}"));
    let mut doc: serde_yaml::Value = parse_yaml(file, text)?;
    for o in overrides {
        let (key, value) = o.split_once('=').ok_or_else(|| bad(o, "expected KEY=VALUE"))?;
        let value: serde_yaml::Value = serde_yaml::from_str(value).map_err(|e| bad(o, &format!("the value is not YAML: {e}")))?;
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(bad(o, "empty key segment"));
        }
        let mut node = &mut doc;
        for part in &parts[..parts.len() - 1] {
            let map = node.as_mapping_mut().ok_or_else(|| bad(o, &format!("'{part}' is inside a value that is not a mapping")))?;
            let k = serde_yaml::Value::String((*part).to_string());
            if !map.contains_key(&k) {
                map.insert(k.clone(), serde_yaml::Value::Mapping(Default::default()));
            }
            node = map.get_mut(&k).ok_or_else(|| bad(o, "cannot descend"))?;
        }
        let map = node.as_mapping_mut().ok_or_else(|| bad(o, "the parent is not a mapping"))?;
        map.insert(serde_yaml::Value::String(parts[parts.len() - 1].to_string()), value);
    }
    to_yaml(&doc)
}

/// Text of a built-in file, by path relative to `configs/`.
pub fn builtin_file(rel: &str) -> Option<&'static str> {
    let rel = rel.trim_start_matches("./");
    BUILTIN_FILES.iter().find(|(p, _)| *p == rel).map(|(_, t)| *t)
}

fn read_relative(file: &str, origin: &Origin, field: &str, rel: &str) -> Result<(String, String)> {
    match origin {
        Origin::Dir(dir) => {
            let path = dir.join(rel);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                Error::config(file, field, format!("cannot read '{}': {e}", path.display()))
            })?;
            Ok((path.display().to_string(), text))
        }
        Origin::Builtin => {
            let text = builtin_file(rel).ok_or_else(|| {
                Error::config(file, field, format!("no built-in file '{rel}'"))
            })?;
            Ok((format!("builtin:{rel}"), text.to_string()))
        }
    }
}
