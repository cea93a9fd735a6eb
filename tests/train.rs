//! The training pipeline on the real Kangaroo ROM, with absurdly small sizes: a run writes its
//! metrics and checkpoints, and resuming from a checkpoint reproduces the next update exactly.

use std::path::{Path, PathBuf};

use groundrl::train::{read_metrics, spawn, Event, Metrics, RunInfo, TrainOptions, Trainer};

/// Stage 1 of Kangaroo with 2 envs × 32 steps, 3 updates, a checkpoint after each.
fn options(out: &Path, workers: usize) -> TrainOptions {
    let overrides = [
        "ppo.envs=2",
        "ppo.steps=32",
        "ppo.minibatches=2",
        "ppo.epochs=2",
        "stage1.total_steps=192",
        "stage1.checkpoint_every=1",
        "stage1.env.max_episode_steps=20",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([format!("stage1.workers={workers}")])
    .collect();
    TrainOptions {
        info: RunInfo { config: "kangaroo".into(), overrides, stage: 1, from: None },
        out: out.to_path_buf(),
        resume: false,
        worker_exe: Some(PathBuf::from(env!("CARGO_BIN_EXE_groundrl"))),
    }
}

/// The metrics of an update without its timings.
fn comparable(m: &Metrics) -> Metrics {
    m.iter().filter(|(k, _)| !k.ends_with("SPS") && !k.ends_with("_s")).map(|(k, v)| (k.clone(), v.clone())).collect()
}

fn run_to_end(opts: &TrainOptions, max_updates: Option<usize>) -> Vec<Event> {
    let handle = spawn(opts, max_updates).unwrap();
    // The views' snapshot: heatmaps of the learned valuations with their proxy and BlendRL's
    // hand-crafted valuation, clause weights and env 0's screen.
    let snap = handle.snapshot().expect("a snapshot is published before the first update");
    let names: Vec<&str> = snap.concepts.iter().map(|c| c.predicate.as_str()).collect();
    assert_eq!(names, ["on_ladder", "left_of_ladder", "right_of_ladder"]);
    for c in &snap.concepts {
        assert!(c.proxy.is_some() && c.handcrafted.is_some(), "{}", c.predicate);
        assert_eq!(c.learned.values.len(), c.learned.cols * c.learned.rows);
        assert_eq!(c.learned.references.len(), 3, "three ladders on level 1");
    }
    assert_eq!(snap.policy_weights.len(), 3);
    let frame = snap.frame.as_ref().expect("env 0 runs in this process");
    assert_eq!(frame.rgb.len(), 210 * 160 * 3);
    assert!(frame.objects.iter().any(|o| o.category == "Player"));
    let mut events = Vec::new();
    loop {
        match handle.next_event(std::time::Duration::from_secs(120)) {
            Some(Event::Finished) => break,
            Some(Event::Failed(e)) => panic!("training failed: {e}"),
            Some(e) => events.push(e),
            None => panic!("no event for two minutes"),
        }
    }
    handle.join().unwrap();
    events
}

#[test]
fn a_run_writes_metrics_and_checkpoints_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let events = run_to_end(&options(&full, 2), None);
    assert_eq!(events.iter().filter(|e| matches!(e, Event::Update(_))).count(), 3);
    let metrics = read_metrics(&full).unwrap();
    assert_eq!(metrics.len(), 3);
    for (i, m) in metrics.iter().enumerate() {
        assert_eq!(m["update"], i + 1);
        assert_eq!(m["global_step"], 64 * (i + 1));
        for key in [
            "charts/SPS",
            "charts/learning_rate",
            "losses/policy_loss",
            "losses/value_loss",
            "losses/entropy",
            "losses/concept_alignment",
            "losses/concept_alignment_coef",
            "losses/approx_kl",
            "losses/clipfrac",
            "losses/grad_norm",
            "charts/blend_beta",
        ] {
            assert!(m.get(key).is_some_and(|v| v.is_number()), "update {}: {key} missing or not a number: {m:?}", i + 1);
        }
        assert_eq!(m["charts/blend_beta"], 0.0, "stage 1 fixes β at 0");
        assert_eq!(m["clause_weights/policy"].as_array().map(Vec::len), Some(3));
    }
    // Episodes are capped at 20 steps, so every update ends some.
    assert!(metrics.iter().all(|m| m["charts/episodes"].as_u64().unwrap_or(0) >= 2), "{metrics:?}");
    // The learning rate decays linearly and the aligner's coefficient anneals (Eq. 4.9).
    let lr: Vec<f64> = metrics.iter().map(|m| m["charts/learning_rate"].as_f64().unwrap()).collect();
    assert!(lr[0] > lr[1] && lr[1] > lr[2], "{lr:?}");
    let ca: Vec<f64> = metrics.iter().map(|m| m["losses/concept_alignment_coef"].as_f64().unwrap()).collect();
    assert!(ca[0] > ca[2] && ca[0] <= 0.3, "{ca:?}");
    assert!(full.join("checkpoints/latest.safetensors").exists());
    assert!(full.join("config.yaml").exists() && full.join("run.json").exists());

    // The same run stopped after two updates and resumed gives the same third update.
    let part = dir.path().join("part");
    run_to_end(&options(&part, 2), Some(2));
    assert_eq!(read_metrics(&part).unwrap().len(), 2);
    // A line written after the checkpoint (as if the process died before the next one) is dropped.
    let mut lines = std::fs::read_to_string(part.join("metrics.jsonl")).unwrap();
    lines.push_str("{\"update\": 3, \"lost\": true}\n");
    std::fs::write(part.join("metrics.jsonl"), lines).unwrap();
    let mut resume = options(&part, 2);
    resume.resume = true;
    run_to_end(&resume, None);
    let resumed = read_metrics(&part).unwrap();
    assert_eq!(resumed.len(), 3);
    for (a, b) in metrics.iter().zip(&resumed) {
        assert_eq!(comparable(a), comparable(b));
    }
}

#[test]
fn a_run_folder_is_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut opts = options(&out, 1);
    opts.info.overrides.push("stage1.total_steps=64".into());
    run_to_end(&opts, None);
    let err = Trainer::new(&opts).err().expect("a second run into the same folder must fail").to_string();
    assert!(err.contains("already holds a run") && err.contains("--resume"), "{err}");
    // Resuming with a different config is refused, naming the run.
    let mut changed = opts.clone();
    changed.resume = true;
    std::fs::write(out.join("run.json"), serde_json::to_string(&RunInfo { overrides: vec!["ppo.envs=4".into()], ..opts.info.clone() }).unwrap()).unwrap();
    let err = Trainer::new(&changed).err().expect("a changed config must be refused").to_string();
    assert!(err.contains("resolves differently"), "{err}");
}

/// The values of a parameter group, by name.
fn group_values(agent: &groundrl::agent::Agent, group: &str) -> Vec<(String, Vec<f32>)> {
    let groups = agent.groups();
    let map = groups.iter().find(|(g, _)| *g == group).unwrap_or_else(|| panic!("no group {group}")).1;
    let data = map.data().lock().unwrap();
    let mut v: Vec<(String, Vec<f32>)> =
        data.iter().map(|(k, var)| (k.clone(), var.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn stage_two_loads_and_freezes_the_stage_one_logic_actor() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("stage1");
    let mut opts = options(&one, 1);
    opts.info.overrides.push("stage1.total_steps=64".into());
    run_to_end(&opts, None);
    let stage1 = groundrl::eval::Subject::from_run(&one, 1).unwrap();
    let learned = group_values(&stage1.agent, "valuations");

    let two = dir.path().join("stage2");
    let overrides = ["ppo.envs=2", "ppo.steps=8", "ppo.minibatches=2", "ppo.epochs=1", "stage2.total_steps=32", "stage2.workers=1"];
    let opts2 = TrainOptions {
        info: RunInfo { config: "kangaroo".into(), overrides: overrides.iter().map(|s| s.to_string()).collect(), stage: 2, from: Some(one.clone()) },
        out: two.clone(),
        resume: false,
        worker_exe: None,
    };
    let mut trainer = Trainer::new(&opts2).unwrap();
    assert_eq!(group_values(&trainer.agent, "valuations"), learned, "stage 2 starts from the stage-1 valuations");
    let neural_before = group_values(&trainer.agent, "neural");
    let blender_before = group_values(&trainer.agent, "blender_valuations");
    let m = trainer.step().unwrap();
    assert!(m["charts/blend_beta"].as_f64().unwrap() > 0.0, "the blender mixes in the neural policy: {m:?}");
    assert_eq!(group_values(&trainer.agent, "valuations"), learned, "frozen in stage 2");
    assert_ne!(group_values(&trainer.agent, "neural"), neural_before, "the CNN trains");
    assert_ne!(group_values(&trainer.agent, "blender_valuations"), blender_before, "the blender's close_by_* train");
    // Without --from, stage 2 says what it needs.
    let mut lone = opts2.clone();
    lone.info.from = None;
    lone.out = dir.path().join("lone");
    let err = Trainer::new(&lone).err().expect("stage 2 needs a stage-1 run").to_string();
    assert!(err.contains("--from"), "{err}");
}
