//! Valuation functions on crafted Kangaroo and Seaquest states: BlendRL's documented truth
//! values (blendrl.md §2.8, §3), the exact predicates, absent objects, and heatmaps.

use candle_core::{DType, Device, Tensor};
use groundrl::config::{Config, Origin};
use groundrl::heatmap::{heatmap, standalone_valuation, Standalone};
use groundrl::logic_policy::{LogicModule, Role};
use groundrl::valuation::{ProxyGrid, ValuationKind};

fn with_handcrafted(game: &str, preds: &[&str]) -> Config {
    let mut spec = Config::builtin(game).unwrap().spec.clone();
    for p in preds {
        spec.valuations.insert((*p).into(), ValuationKind::Handcrafted);
    }
    Config::from_spec(game, spec, Origin::Builtin).unwrap()
}

fn state(e: usize, rows: &[(usize, [f64; 4])]) -> Tensor {
    let mut s = vec![0.0; e * 4];
    for (r, v) in rows {
        s[r * 4..r * 4 + 4].copy_from_slice(v);
    }
    Tensor::from_vec(s, (1, e, 4), &Device::Cpu).unwrap()
}

const LADDERS: [(usize, [f64; 4]); 3] =
    [(14, [1.0, 136.0, 149.0, 0.0]), (15, [1.0, 24.0, 102.0, 0.0]), (16, [1.0, 136.0, 54.0, 0.0])];

fn values(module: &LogicModule, name: &str, s: &Tensor) -> Vec<f64> {
    let v = module.valuations.get(name).unwrap_or_else(|| panic!("no valuation {name}"));
    v.forward(module.valuations.context(), s).unwrap().to_vec2::<f64>().unwrap().remove(0)
}

#[test]
fn kangaroo_handcrafted_values_match_blendrl() {
    let config = with_handcrafted("kangaroo", &["on_ladder", "left_of_ladder", "right_of_ladder", "close_by_monkey", "close_by_throwncoconut"]);
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    let blending = LogicModule::new(&config, Role::Blending, &Device::Cpu, DType::F64).unwrap();
    // K1: player (60, 160) on the bottom floor; K2 = K1 + a monkey at (80, 165).
    let mut rows = vec![(0, [1.0, 60.0, 160.0, 12.0])];
    rows.extend(LADDERS);
    let k1 = state(40, &rows);
    // left_of_ladder(player, ladder1) = 0.99 (136 − 60 > 3) · 0.99 (same floor) = 0.9801 (BlendRL §2.8).
    let left = values(&policy, "left_of_ladder", &k1);
    assert!((left[0] - 0.9801).abs() < 1e-12);
    // Ladder 2 is on floor 1: 0.01 · 0.01; absent ladders 4–6 are 0, never 0.01.
    assert!((left[1] - 0.0001).abs() < 1e-12);
    assert_eq!(&left[3..], &[0.0, 0.0, 0.0]);
    // on_ladder(player, ladder2): 36 points apart and another floor. BlendRL gave 0.01 (no floor
    // test, §9.5); with the floor test it is 0.01 · 0.01.
    assert!((values(&policy, "on_ladder", &k1)[1] - 0.0001).abs() < 1e-12);
    // right_of_ladder: only ladder 2 is left of the player, but on another floor.
    let right = values(&policy, "right_of_ladder", &k1);
    assert!((right[0] - 0.0099).abs() < 1e-12 && (right[1] - 0.0099).abs() < 1e-12);
    rows.push((2, [1.0, 80.0, 165.0, 0.0]));
    let k2 = state(40, &rows);
    // close_by_monkey(player, monkey1) = 0.99 (distance 20.6 < 32) · 0.99 (in field) = 0.9801.
    let close = values(&blending, "close_by_monkey", &k2);
    assert!((close[0] - 0.9801).abs() < 1e-12, "{close:?}");
    assert_eq!(&close[1..], &[0.0, 0.0, 0.0]);
    // nothing_around reads the monkey rows of the layout (BlendRL read stale rows, §9.3).
    assert!((values(&blending, "nothing_around", &k2)[0] - (1.0 - 0.9801)).abs() < 1e-12);
    assert_eq!(values(&blending, "nothing_around", &k1)[0], 1.0);
    // A thrown coconut far away: visible but not close → 0.01 · 0.99.
    rows.push((7, [1.0, 140.0, 40.0, 0.0]));
    let tc = values(&blending, "close_by_throwncoconut", &state(40, &rows));
    assert!((tc[0] - 0.0099).abs() < 1e-12);
}

#[test]
fn kangaroo_floor_bands_are_half_open() {
    let config = with_handcrafted("kangaroo", &["on_ladder", "same_level_ladder"]);
    let mut spec = config.spec.clone();
    spec.programs.policy = "rules/kangaroo/blendrl/policy.lp".into();
    let config = Config::from_spec("kangaroo-blendrl", spec, Origin::Builtin).unwrap();
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    // Climbing the bottom ladder, py + 10 = 124 exactly: BlendRL's strict bands put the player on
    // no floor; the half-open band [124, 172) keeps it on the ladder's floor.
    let mut rows = vec![(0, [1.0, 136.0, 114.0, 0.0])];
    rows.extend(LADDERS);
    let s = state(40, &rows);
    assert!((values(&policy, "same_level_ladder", &s)[0] - 0.99).abs() < 1e-12);
    assert!((values(&policy, "on_ladder", &s)[0] - 0.9801).abs() < 1e-12);
}

#[test]
fn seaquest_handcrafted_and_exact_values() {
    let config = with_handcrafted("seaquest", &["left_of_diver", "right_of_diver", "higher_than_diver", "deeper_than_diver", "close_by_enemy", "close_by_missile"]);
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    let blending = LogicModule::new(&config, Role::Blending, &Device::Cpu, DType::F64).unwrap();
    let mut rows = vec![
        (0, [1.0, 76.0, 100.0, 4.0]),
        (25, [1.0, 120.0, 130.0, 0.0]), // diver 1: right of and below the player
        (26, [1.0, 40.0, 98.0, 0.0]),   // diver 2: left, same depth (|Δy| ≤ 4)
        (35, [1.0, 49.0, 170.0, 20.0]), // oxygen 20 < 24
        (13, [1.0, 76.0, 140.0, 0.0]),  // submarine 40 below: Euclidean distance 40 < 48
        (5, [1.0, 130.0, 100.0, 0.0]),  // shark 54 to the right: not close (x-only BlendRL: not close either)
    ];
    let s = state(42, &rows);
    assert_eq!(values(&policy, "left_of_diver", &s)[..2], [0.99, 0.01]);
    assert_eq!(values(&policy, "right_of_diver", &s)[..2], [0.01, 0.99]);
    assert_eq!(values(&policy, "higher_than_diver", &s)[..2], [0.99, 0.01]);
    assert_eq!(values(&policy, "deeper_than_diver", &s)[..2], [0.01, 0.01]);
    assert_eq!(values(&policy, "left_of_diver", &s)[2..], [0.0, 0.0], "absent divers are 0");
    assert_eq!(values(&policy, "oxygen_low", &s), vec![1.0]);
    assert_eq!(values(&policy, "full_divers", &s), vec![0.0]);
    // close_by_enemy ranges over sharks then submarines (the union type): 24 atoms.
    let enemy = values(&blending, "close_by_enemy", &s);
    assert_eq!(enemy.len(), 24);
    assert!((enemy[4] - 0.01).abs() < 1e-12, "shark at 54 points is not close");
    assert!((enemy[12] - 0.99).abs() < 1e-12, "submarine straight below at 40 points is close (Euclidean)");
    assert_eq!(values(&blending, "visible_diver", &s)[..3], [1.0, 1.0, 0.0]);
    // Six collected divers in the layout's CollectedDiver rows 36–41 (BlendRL read 37–42, §9.4).
    for r in 36..42 {
        rows.push((r, [1.0, 60.0 + r as f64, 178.0, 0.0]));
    }
    assert_eq!(values(&policy, "full_divers", &state(42, &rows)), vec![1.0]);
}

#[test]
fn absent_objects_never_make_an_atom_true() {
    let config = Config::builtin("kangaroo").unwrap();
    let policy = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    policy.valuations.reseed(1).unwrap();
    // Only the player: every learned atom relates it to an absent ladder.
    let s = state(40, &[(0, [1.0, 80.0, 100.0, 0.0])]).to_dtype(DType::F32).unwrap();
    let ext = policy.valuations.forward(&s).unwrap().to_vec2::<f32>().unwrap();
    assert!(ext[0].iter().all(|v| *v == 0.0), "{:?}", ext[0]);
    // A proxy that is 1 everywhere, used directly, is still 0 for absent objects.
    let mut module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    let ones = ProxyGrid::from_fn(5, &Device::Cpu, |_, _| 1.0).unwrap();
    module.valuations.replace("on_ladder", ValuationKind::Proxy("ones".into()), groundrl::valuation::Valuation::Proxy(ones)).unwrap();
    let mut rows = vec![(0, [1.0, 80.0, 100.0, 0.0])];
    rows.extend(LADDERS);
    let v = values_f32(&module, "on_ladder", &state(40, &rows));
    assert_eq!(v, vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
}

fn values_f32(module: &LogicModule, name: &str, s: &Tensor) -> Vec<f32> {
    let s = s.to_dtype(DType::F32).unwrap();
    let v = module.valuations.get(name).unwrap();
    v.forward(module.valuations.context(), &s).unwrap().to_vec2::<f32>().unwrap().remove(0)
}

#[test]
fn heatmaps_take_the_maximum_over_reference_objects() {
    let config = Config::builtin("kangaroo").unwrap();
    let module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F64).unwrap();
    let block = module.ground.extensional_block("on_ladder").unwrap();
    let mut rows = vec![(0, [1.0, 80.0, 100.0, 0.0])];
    rows.extend(LADDERS);
    let scene = state(40, &rows).squeeze(0).unwrap();
    let ctx = module.valuations.context();
    // Hand-crafted: true within 4 points of a ladder's x on the ladder's floor.
    let hv = standalone_valuation(block, Standalone::HandCrafted, &Device::Cpu).unwrap();
    let map = heatmap(&hv, ctx, &scene, 80, 105).unwrap();
    assert_eq!((map.cols, map.rows, map.values.len()), (80, 105, 80 * 105));
    assert_eq!(map.source, "handcrafted");
    assert_eq!(map.references, vec![[136.0, 149.0], [24.0, 102.0], [136.0, 54.0]]);
    assert!((map.at_point(137.0, 155.0) - 0.9801).abs() < 1e-6, "on the bottom ladder");
    assert!((map.at_point(25.0, 95.0) - 0.9801).abs() < 1e-6, "on the middle ladder");
    assert!(map.at_point(80.0, 155.0) < 0.01, "between ladders");
    // A proxy used as valuation: high where the player is within 0.05 of a ladder in x, any y.
    let grid = ProxyGrid::from_fn(49, &Device::Cpu, |dx, _| if dx.abs() < 0.05 { 1.0 } else { 0.0 }).unwrap();
    let pv = standalone_valuation(block, Standalone::Proxy(grid, "test".into()), &Device::Cpu).unwrap();
    let map = heatmap(&pv, ctx, &scene, 80, 105).unwrap();
    assert!(map.at_point(25.0, 20.0) > 0.9 && map.at_point(80.0, 20.0) < 0.1);
    // Learned: same function, same code path, values in (0, 1).
    let lv = module.valuations.get("on_ladder").unwrap();
    let map = heatmap(lv, ctx, &scene, 16, 21).unwrap();
    assert_eq!(map.source, "learned");
    assert!(map.values.iter().all(|v| *v > 0.0 && *v < 1.0));
}
