//! The concept aligner (Eq. 4.7–4.9): fitting a proxy, the annealed coefficient, and concept
//! misalignment in miniature (Section 6.1).

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use groundrl::aligner::ConceptAligner;
use groundrl::config::{AlignerSpec, Config};
use groundrl::logic_policy::{LogicModule, Role};
use groundrl::valuation::ProxyGrid;

fn adam(vars: Vec<candle_core::Var>, lr: f64) -> AdamW {
    AdamW::new(vars, ParamsAdamW { lr, weight_decay: 0.0, ..Default::default() }).unwrap()
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

#[test]
fn fitting_a_proxy_with_the_aligner_alone_reaches_the_proxy_entropy() {
    let config = Config::builtin("kangaroo").unwrap();
    let module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    module.valuations.reseed(11).unwrap();
    let mut aligner = ConceptAligner::new(&config.spec.aligner, &Device::Cpu, DType::F32).unwrap();
    assert_eq!(aligner.grid().dims(), &[49 * 49, 2]);
    // A smooth "left of" proxy: the ladder is to the right (Δx < 0) on the same floor.
    let proxy = ProxyGrid::from_fn(49, &Device::Cpu, |dx, dy| sigmoid(-12.0 * dx) * sigmoid(10.0 * (0.2 - dy.abs()))).unwrap();
    aligner.set_proxy("left_of_ladder", &proxy).unwrap();
    let entropy = aligner.proxy_entropy(&module.valuations).unwrap();
    let mut opt = adam(module.valuations.varmap().all_vars(), 1e-2);
    let first = aligner.loss(&module.valuations).unwrap().unwrap().to_scalar::<f32>().unwrap() as f64;
    let mut last = first;
    for _ in 0..400 {
        let loss = aligner.loss(&module.valuations).unwrap().unwrap();
        opt.backward_step(&loss).unwrap();
        last = loss.to_scalar::<f32>().unwrap() as f64;
    }
    assert!(first - entropy > 0.05, "an untrained MLP is far from the proxy ({first} vs H = {entropy})");
    assert!(last - entropy < 0.01, "L_CA {last} should approach the proxy entropy {entropy}");
}

#[test]
fn the_coefficient_anneals_as_eq_4_9() {
    let spec = AlignerSpec { grid: 5, c_ca: 0.3, gamma_ca: 1.0, ..Default::default() };
    let a = ConceptAligner::new(&spec, &Device::Cpu, DType::F32).unwrap();
    assert!((a.coefficient(0, 100) - 0.3).abs() < 1e-12);
    assert!((a.coefficient(50, 100) - 0.15).abs() < 1e-12);
    assert!(a.coefficient(100, 100).abs() < 1e-12);
    let spec = AlignerSpec { gamma_ca: 0.0, ..spec };
    let a = ConceptAligner::new(&spec, &Device::Cpu, DType::F32).unwrap();
    assert!((a.coefficient(100, 100) - 0.3).abs() < 1e-12, "γ_CA = 0 never attenuates");
}

/// A tiny world with one player and three ladders, and a program that climbs or waits.
fn tiny_config(dir: &std::path::Path) -> Config {
    std::fs::write(
        dir.join("policy.lp"),
        "pred on_ladder(player, ladder).\npred visible_player(player).\n\
         up_ladder() :- on_ladder(player, Ladder)\n5.0 :: noop_wait() :- visible_player(player)\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("blending.lp"),
        "pred visible_player(player).\nneural_agent() :- visible_player(player)\nlogic_agent() :- visible_player(player)\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("tiny.yaml"),
        "game: tiny\nobjects:\n  - { category: Player, max: 1 }\n  - { category: Ladder, max: 3 }\n\
         programs: { policy: policy.lp, blending: blending.lp }\nvaluations: { on_ladder: learned }\n",
    )
    .unwrap();
    Config::load(dir.join("tiny.yaml")).unwrap()
}

/// States as offsets player − ladder (in points) for the three ladders, player at (80, 120).
fn states(offsets: &[[(f64, f64); 3]]) -> Tensor {
    let mut s = Vec::new();
    for o in offsets {
        s.extend_from_slice(&[1.0, 80.0, 120.0, 0.0]);
        for (dx, dy) in o {
            s.extend_from_slice(&[1.0, 80.0 - dx, 120.0 - dy, 0.0]);
        }
    }
    Tensor::from_vec(s, (offsets.len(), 4, 4), &Device::Cpu).unwrap().to_dtype(DType::F32).unwrap()
}

/// Trains from an unlucky start (the MLP already prefers the ladder one floor above) on the
/// reward-only signal (climb when on a ladder, wait otherwise), with or without the aligner.
/// Returns (v at the right ladder's offset (0, 0), v at the wrong ladder's offset (0, 48)).
fn misalignment_run(c_ca: f64) -> (f32, f32, f32) {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_config(dir.path());
    let module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    module.valuations.reseed(5).unwrap();
    let spec = AlignerSpec { grid: 49, c_ca, gamma_ca: 0.0, ..Default::default() };
    let mut aligner = ConceptAligner::new(&spec, &Device::Cpu, DType::F32).unwrap();
    let h = 210.0;
    // An LLM-style proxy: the player overlaps the ladder (8×35 points) horizontally and vertically.
    let bump = |cx: f64, cy: f64| move |dx: f64, dy: f64| sigmoid(60.0 * (0.05 - (dx - cx).abs())) * sigmoid(40.0 * (0.14 - (dy - cy).abs()));
    // The unlucky start: a few aligner steps towards the wrong ladder (one floor above).
    aligner.set_proxy("on_ladder", &ProxyGrid::from_fn(49, &Device::Cpu, bump(0.0, 48.0 / h)).unwrap()).unwrap();
    let mut opt = adam(module.valuations.varmap().all_vars(), 1e-2);
    for _ in 0..150 {
        opt.backward_step(&aligner.loss(&module.valuations).unwrap().unwrap()).unwrap();
    }
    // The LLM's (correct) proxy: on the ladder means zero offset.
    aligner.set_proxy("on_ladder", &ProxyGrid::from_fn(49, &Device::Cpu, bump(0.0, 0.0)).unwrap()).unwrap();
    // Whenever the player is on ladder A, ladder B is one floor above and C elsewhere: the
    // reward cannot tell which ladder the player is on (the state s of Section 6.1).
    // The player climbs ladder A (up to 3 points beside it, 15 above or below its centre).
    let on: Vec<[(f64, f64); 3]> = (0..8).map(|i| {
        let (dx, dy) = ((i % 4) as f64 * 2.0 - 3.0, (i as f64 - 3.5) * 4.0);
        [(dx, dy), (dx, dy + 48.0), (60.0 + dx, dy - 40.0)]
    }).collect();
    let off: Vec<[(f64, f64); 3]> = (0..10).map(|i| {
        // Off a ladder, both A and B lie beside the player, symmetrically.
        let dx = if i % 2 == 0 { 24.0 + 6.0 * i as f64 } else { -24.0 - 6.0 * i as f64 };
        let dy = (i as f64 - 4.5) * 2.0;
        [(dx, dy), (dx, dy + 48.0), (60.0, 30.0 + 4.0 * i as f64)]
    }).collect();
    let s_on = states(&on);
    let s_off = states(&off);
    let mut opt = adam(module.valuations.varmap().all_vars(), 5e-3);
    for _ in 0..400 {
        // −log π(UP | on) − log π(NOOP | off): the policy gradient with advantage 1 for the right action.
        let p_on = module.forward(&s_on).unwrap().probs.narrow(1, 2, 1).unwrap();
        let p_off = module.forward(&s_off).unwrap().probs.narrow(1, 0, 1).unwrap();
        let mut loss = ((p_on.log().unwrap().mean_all().unwrap() + p_off.log().unwrap().mean_all().unwrap()).unwrap().neg()).unwrap();
        if c_ca > 0.0 {
            let l_ca = aligner.loss(&module.valuations).unwrap().unwrap();
            loss = (loss + (l_ca * c_ca).unwrap()).unwrap();
        }
        opt.backward_step(&loss).unwrap();
    }
    let mlp = module.valuations.learned().next().unwrap().1;
    let probe = Tensor::from_vec(vec![0.0f32, 0.0, 0.0, (48.0 / h) as f32], (2, 2), &Device::Cpu).unwrap();
    let v = mlp.forward(&probe).unwrap().to_vec1::<f32>().unwrap();
    let p_up = module.forward(&s_on).unwrap().probs.narrow(1, 2, 1).unwrap().mean_all().unwrap().to_scalar::<f32>().unwrap();
    (v[0], v[1], p_up)
}

#[test]
fn the_aligner_fixes_concept_misalignment_in_miniature() {
    let (right_off, wrong_off, p_off) = misalignment_run(0.0);
    let (right_on, wrong_on, p_on) = misalignment_run(1.0);
    // Both agents solve the task: the reward is satisfied by either grounding.
    assert!(p_off > 0.9 && p_on > 0.9, "π(up | on a ladder): {p_off} without, {p_on} with the aligner");
    // Reward only: on_ladder stays grounded on the ladder one floor above.
    assert!(wrong_off > 0.5 && right_off < 0.5, "aligner off: v(0,0) = {right_off}, v(0,48) = {wrong_off}");
    // With the aligner: grounded on the ladder the player is on.
    assert!(right_on > 0.5 && wrong_on < 0.5, "aligner on: v(0,0) = {right_on}, v(0,48) = {wrong_on}");
}

/// L_CA of an aligner, as f64.
fn loss_value(aligner: &ConceptAligner, module: &LogicModule) -> f64 {
    aligner.loss(&module.valuations).unwrap().unwrap().to_dtype(DType::F64).unwrap().to_scalar::<f64>().unwrap()
}

#[test]
fn the_shipped_primitive_proxies_align_every_learned_predicate() {
    for game in ["kangaroo", "seaquest"] {
        let config = Config::builtin(game).unwrap();
        for role in [Role::Policy, Role::Blending] {
            let module = LogicModule::new(&config, role, &Device::Cpu, DType::F32).unwrap();
            module.valuations.reseed(3).unwrap();
            let aligner = ConceptAligner::from_config(&config, &module.valuations, &Device::Cpu, DType::F32).unwrap();
            let learned: Vec<&str> = module.valuations.learned().map(|(n, _)| n).collect();
            assert!(!learned.is_empty());
            assert_eq!(aligner.predicates().collect::<Vec<_>>(), { let mut l = learned.clone(); l.sort(); l }, "{game}");
            let entropy = aligner.proxy_entropy(&module.valuations).unwrap();
            let first = loss_value(&aligner, &module);
            assert!(first.is_finite() && entropy.is_finite());
            // The warm-up fit: L_CA alone, 40 Adam steps.
            let fitted = aligner.fit(&module.valuations, 40, 1e-2).unwrap().unwrap();
            let last = loss_value(&aligner, &module);
            assert!((fitted - last).abs() < 1e-6);
            assert!(last.is_finite() && last < 0.7 * first, "{game} {learned:?}: L_CA {first} → {last}");
            assert!(last >= entropy - 1e-4, "L_CA {last} is bounded below by the proxy entropy {entropy}");
        }
    }
}

#[test]
fn proxies_mix_primitives_and_files_and_the_folder_form_still_works() {
    // Map form: a grid file for on_ladder, primitives for three others, none for the coconut.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/valid_configs/proxy_primitives.yaml");
    let config = Config::load(&path).unwrap();
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    let aligner = ConceptAligner::from_config(&config, &policy.valuations, &Device::Cpu, DType::F32).unwrap();
    assert_eq!(aligner.predicates().collect::<Vec<_>>(), ["left_of_ladder", "on_ladder", "right_of_ladder"]);
    // The 5×5 file grid is 1 at the zero offset only; interpolated onto the 49-grid.
    let on = aligner.target("on_ladder").unwrap().to_vec1::<f32>().unwrap();
    assert!((on[24 * 49 + 24] - 1.0).abs() < 1e-5 && on[0].abs() < 1e-6);
    let blending = LogicModule::new(&config, Role::Blending, &Device::Cpu, DType::F32).unwrap();
    let aligner = ConceptAligner::from_config(&config, &blending.valuations, &Device::Cpu, DType::F32).unwrap();
    assert_eq!(aligner.predicates().collect::<Vec<_>>(), ["close_by_monkey"], "close_by_throwncoconut has no entry");
    assert!(loss_value(&aligner, &blending).is_finite());

    // Folder form: one <predicate>.json per learned predicate.
    let dir = tempfile::tempdir().unwrap();
    let tiny = tiny_config(dir.path());
    std::fs::create_dir(dir.path().join("grids")).unwrap();
    let grid = ProxyGrid::from_fn(49, &Device::Cpu, |dx, dy| sigmoid(-40.0 * dx.abs() + 2.0) * sigmoid(-20.0 * dy.abs() + 2.0)).unwrap();
    std::fs::write(dir.path().join("grids/on_ladder.json"), grid.to_json(Some("on_ladder"), None)).unwrap();
    let text = std::fs::read_to_string(dir.path().join("tiny.yaml")).unwrap() + "aligner: { proxies: grids }\n";
    std::fs::write(dir.path().join("tiny.yaml"), text).unwrap();
    let tiny = Config::load(dir.path().join("tiny.yaml")).unwrap_or_else(|e| panic!("{e} (was {})", tiny.file));
    let module = LogicModule::new(&tiny, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    let aligner = ConceptAligner::from_config(&tiny, &module.valuations, &Device::Cpu, DType::F32).unwrap();
    assert_eq!(aligner.predicates().collect::<Vec<_>>(), ["on_ladder"]);
    let got = aligner.target("on_ladder").unwrap().to_vec1::<f32>().unwrap();
    assert!(got.iter().zip(grid.values()).all(|(a, b)| (a - b).abs() < 1e-5));
}
