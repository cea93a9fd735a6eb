//! Reasoning and the action distribution of Eq. 2.24 on the real Kangaroo and Seaquest configs:
//! hand-computed values, batch independence, and gradients through reasoning.

use candle_core::{DType, Device, Tensor};
use groundrl::config::{Config, Origin};
use groundrl::logic_policy::{LogicModule, Role};
use groundrl::valuation::ValuationKind;

const UP: usize = 2;
const RIGHT: usize = 3;
const LEFT: usize = 4;

/// The Kangaroo config with every spatial predicate hand-crafted (BlendRL's valuations).
fn kangaroo_handcrafted() -> Config {
    let base = Config::builtin("kangaroo").unwrap();
    let mut spec = base.spec.clone();
    for p in ["on_ladder", "left_of_ladder", "right_of_ladder", "close_by_monkey", "close_by_throwncoconut"] {
        spec.valuations.insert(p.into(), ValuationKind::Handcrafted);
    }
    Config::from_spec("kangaroo-handcrafted", spec, Origin::Builtin).unwrap()
}

/// A Kangaroo state [E, 4] with level-0 ladders and the player at (px, py); `extra` adds
/// (row, x, y) objects.
fn kangaroo_state(px: f64, py: f64, extra: &[(usize, f64, f64)]) -> Vec<f64> {
    let mut s = vec![0.0; 40 * 4];
    let mut put = |row: usize, x: f64, y: f64| s[row * 4..row * 4 + 4].copy_from_slice(&[1.0, x, y, 0.0]);
    put(0, px, py);
    for (i, (x, y)) in [(136.0, 149.0), (24.0, 102.0), (136.0, 54.0)].iter().enumerate() {
        put(14 + i, *x, *y);
    }
    for &(r, x, y) in extra {
        put(r, x, y);
    }
    s
}

fn batch(states: &[Vec<f64>], dtype: DType) -> Tensor {
    let flat: Vec<f64> = states.concat();
    Tensor::from_vec(flat, (states.len(), 40, 4), &Device::Cpu).unwrap().to_dtype(dtype).unwrap()
}

/// Soft-or of Eq. 2.22–2.23 written out: y = γ ln Σ e^{x/γ}, divided by max(1, y).
fn softor(xs: &[f64], gamma: f64) -> f64 {
    let y = gamma * xs.iter().map(|x| (x / gamma).exp()).sum::<f64>().ln();
    y / y.max(1.0)
}

#[test]
fn action_distribution_matches_hand_computed_eq_2_24() {
    let config = kangaroo_handcrafted();
    let module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    // K0: the player stands on the bottom ladder (136, 160), BlendRL's golden state (§2.8).
    let out = module.forward(&batch(&[kangaroo_state(136.0, 160.0, &[])], DType::F64)).unwrap();
    // Hand-crafted atoms (0.99/0.01 rules, blendrl.md §3.2, with on_ladder's floor test):
    //   on_ladder:       ladder1 0.99·0.99, ladder2 0.01·0.01, ladder3 0.99·0.01, ladders 4–6 absent 0
    //   right_of_ladder: ladder1 0.01·0.99, ladder2 0.99·0.01, ladder3 0.01·0.01, absent 0
    //   left_of_ladder:  ladder1 0.01·0.99, ladder2 0.01·0.01, ladder3 0.01·0.01, absent 0
    let g = 0.01;
    let v_up = softor(&[0.9801, 0.0001, 0.0099, 0.0, 0.0, 0.0], g);
    let v_left = softor(&[0.0099, 0.0099, 0.0001, 0.0, 0.0, 0.0], g);
    let v_right = softor(&[0.0099, 0.0001, 0.0001, 0.0, 0.0, 0.0], g);
    // Eq. 2.24 with w = 10 for all three clauses (the config's fixed stage-1 weights).
    let z = [(10.0 * v_up).exp(), (10.0 * v_left).exp(), (10.0 * v_right).exp()];
    let sum: f64 = z.iter().sum();
    let want = [z[0] / sum, z[2] / sum, z[1] / sum]; // ALE order: UP, RIGHT, LEFT
    let probs = out.probs.to_vec2::<f64>().unwrap();
    for (a, w) in [UP, RIGHT, LEFT].iter().zip(want) {
        assert!((probs[0][*a] - w).abs() < 1e-9, "action {a}: {} vs {w}", probs[0][*a]);
    }
    // Actions no head names get probability 0; the distribution sums to 1.
    assert_eq!(probs[0][0], 0.0);
    assert_eq!(probs[0][1], 0.0);
    assert!(probs[0][5..].iter().all(|p| *p == 0.0));
    assert!((probs[0].iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // The clause values themselves.
    let cv = out.clause_values.to_vec2::<f64>().unwrap();
    assert!((cv[0][0] - v_up).abs() < 1e-12 && (cv[0][1] - v_left).abs() < 1e-12 && (cv[0][2] - v_right).abs() < 1e-12);
    assert!(probs[0][UP] > 0.99, "standing on a ladder, the logic actor climbs");
}

#[test]
fn a_states_distribution_is_the_same_alone_and_in_any_batch() {
    let config = Config::builtin("kangaroo").unwrap();
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    policy.valuations.reseed(7).unwrap();
    let blender = LogicModule::new(&config, Role::Blending, &Device::Cpu, DType::F32).unwrap();
    blender.valuations.reseed(8).unwrap();
    let states = vec![
        kangaroo_state(136.0, 160.0, &[]),
        kangaroo_state(60.0, 160.0, &[]),
        kangaroo_state(60.0, 160.0, &[(2, 80.0, 165.0)]),
        kangaroo_state(100.0, 64.0, &[(7, 104.0, 60.0)]),
    ];
    for module in [&policy, &blender] {
        let together = module.forward(&batch(&states, DType::F32)).unwrap().probs.to_vec2::<f32>().unwrap();
        for (i, s) in states.iter().enumerate() {
            let alone = module.forward(&batch(std::slice::from_ref(s), DType::F32)).unwrap().probs.to_vec2::<f32>().unwrap();
            for (a, b) in alone[0].iter().zip(&together[i]) {
                assert!((a - b).abs() < 1e-6, "state {i}: {a} alone vs {b} in the batch");
            }
            // Inside a batch of copies of another state too.
            let mixed = vec![states[(i + 1) % 4].clone(), s.clone(), states[(i + 2) % 4].clone()];
            let m = module.forward(&batch(&mixed, DType::F32)).unwrap().probs.to_vec2::<f32>().unwrap();
            for (a, b) in alone[0].iter().zip(&m[1]) {
                assert!((a - b).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn seaquest_programs_reason_over_their_layout() {
    let base = Config::builtin("seaquest").unwrap();
    let mut spec = base.spec.clone();
    for p in ["left_of_diver", "right_of_diver", "higher_than_diver", "deeper_than_diver", "close_by_enemy", "close_by_missile"] {
        spec.valuations.insert(p.into(), ValuationKind::Handcrafted);
    }
    let config = Config::from_spec("seaquest-handcrafted", spec, Origin::Builtin).unwrap();
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    let blender = LogicModule::new(&config, Role::Blending, &Device::Cpu, DType::F64).unwrap();
    let e = config.layout.num_rows();
    assert_eq!(e, 42);
    let mut s = vec![0.0; e * 4];
    let mut put = |row: usize, v: [f64; 4]| s[row * 4..row * 4 + 4].copy_from_slice(&v);
    put(0, [1.0, 76.0, 100.0, 4.0]); // player
    put(25, [1.0, 120.0, 130.0, 0.0]); // a diver right of and below the player
    put(35, [1.0, 49.0, 170.0, 64.0]); // full oxygen
    let state = Tensor::from_vec(s.clone(), (1, e, 4), &Device::Cpu).unwrap();
    let p = policy.forward(&state).unwrap().probs.to_vec2::<f64>().unwrap();
    // right_diver and down_diver are true (0.99), the others false: RIGHT and DOWN share the mass.
    assert!((p[0][RIGHT] - p[0][5]).abs() < 1e-9 && p[0][RIGHT] > 0.45, "{:?}", &p[0][..6]);
    let beta = blender.forward(&state).unwrap().probs.to_vec2::<f64>().unwrap()[0][0];
    assert!(beta < 0.01, "no enemy near, a diver visible: the logic agent decides (β = {beta})");
    // A shark 14 points away: close_by_enemy fires and both blending heads are true.
    put_row(&mut s, 1, [1.0, 90.0, 100.0, 0.0]);
    let state = Tensor::from_vec(s, (1, e, 4), &Device::Cpu).unwrap();
    let beta = blender.forward(&state).unwrap().probs.to_vec2::<f64>().unwrap()[0][0];
    // neural_agent via close_by_enemy (0.99) against logic_agent via visible_diver (1.0), the
    // other clauses near 0: β = Σ_neural e^{10 v} / Σ_all e^{10 v} ≈ e^{9.9} / (e^{9.9} + e^{10} + 3) ≈ 0.47.
    assert!((0.3..0.7).contains(&beta), "β = {beta}");
}

fn put_row(s: &mut [f64], row: usize, v: [f64; 4]) {
    s[row * 4..row * 4 + 4].copy_from_slice(&v);
}

#[test]
fn gradients_reach_the_valuation_mlps_through_reasoning() {
    // Finite differences in f64: d/dθ of −log π(UP|K0) − log π(RIGHT|K1) for a few MLP weights.
    let config = Config::builtin("kangaroo").unwrap();
    let module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    module.valuations.reseed(3).unwrap();
    let states = batch(&[kangaroo_state(136.0, 160.0, &[]), kangaroo_state(60.0, 160.0, &[])], DType::F64);
    let loss = |m: &LogicModule| -> Tensor {
        let p = m.forward(&states).unwrap().probs;
        let up = p.get(0).unwrap().get(UP).unwrap().log().unwrap();
        let right = p.get(1).unwrap().get(RIGHT).unwrap().log().unwrap();
        (up + right).unwrap().neg().unwrap()
    };
    let grads = loss(&module).backward().unwrap();
    let data = module.valuations.varmap().data().lock().unwrap();
    let mut checked = 0;
    for name in ["on_ladder.fc0.weight", "left_of_ladder.fc1.weight", "right_of_ladder.out.bias", "on_ladder.out.weight"] {
        let var = data.get(name).unwrap_or_else(|| panic!("no parameter {name}"));
        let g = grads.get(var.as_tensor()).expect("gradient reaches the MLP").flatten_all().unwrap().to_vec1::<f64>().unwrap();
        let orig = var.as_tensor().flatten_all().unwrap().to_vec1::<f64>().unwrap();
        for idx in [0, orig.len() / 2, orig.len() - 1] {
            let h = 1e-6;
            let mut plus = orig.clone();
            plus[idx] += h;
            var.set(&Tensor::from_vec(plus, var.dims(), &Device::Cpu).unwrap()).unwrap();
            let lp = loss(&module).to_scalar::<f64>().unwrap();
            let mut minus = orig.clone();
            minus[idx] -= h;
            var.set(&Tensor::from_vec(minus, var.dims(), &Device::Cpu).unwrap()).unwrap();
            let lm = loss(&module).to_scalar::<f64>().unwrap();
            var.set(&Tensor::from_vec(orig.clone(), var.dims(), &Device::Cpu).unwrap()).unwrap();
            let fd = (lp - lm) / (2.0 * h);
            assert!((fd - g[idx]).abs() < 1e-5 * (1.0 + fd.abs()), "{name}[{idx}]: autograd {} vs finite difference {fd}", g[idx]);
            checked += usize::from(g[idx].abs() > 1e-9);
        }
    }
    assert!(checked >= 4, "most checked gradients are non-zero ({checked})");
}
