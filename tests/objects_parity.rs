//! Parity with OCAtari 2.2.1: the Rust extraction reproduces, field for field, the object lists
//! that OCAtari (and HackAtari 0.0.6 for modified games) returned on recorded play. The fixtures
//! in tests/fixtures/objects were made by tools/make_object_fixtures.py (random, modified and
//! scripted runs that reach the goals); each line holds the RAM that OCAtari's detection read and
//! the hud=True slot list it returned.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use groundrl::objects::{Game, GameObject};
use serde_json::Value;

pub fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/objects");
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.to_string_lossy().ends_with(".jsonl.gz")).collect();
    files.sort();
    files
}

pub fn lines(path: &Path) -> Vec<Value> {
    let f = flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap());
    BufReader::new(f).lines().map(|l| serde_json::from_str(&l.unwrap()).unwrap()).collect()
}

fn expected(slot: &Value) -> Option<GameObject> {
    let a = slot.as_array()?;
    let int = |i: usize| a[i].as_i64().map(|v| v as i32);
    let cat = a[0].as_str().unwrap().to_string();
    Some(GameObject {
        category: Box::leak(cat.into_boxed_str()),
        x: int(1).unwrap(),
        y: int(2).unwrap(),
        w: int(3).unwrap(),
        h: int(4).unwrap(),
        orientation: a[5].as_u64().map(|v| v as u8),
        value: int(6),
    })
}

fn ram(line: &Value) -> [u8; 128] {
    let v: Vec<u8> = line["ram"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap() as u8).collect();
    v.try_into().unwrap()
}

#[test]
fn rust_extraction_matches_ocatari_field_for_field() {
    let files = fixtures();
    assert!(files.len() >= 16, "fixtures missing");
    let mut steps = 0;
    for path in &files {
        let lines = lines(path);
        let game = Game::from_name(lines[0]["game"].as_str().unwrap()).unwrap();
        for hud in [true, false] {
            let mut det = game.detector(hud);
            for (n, line) in lines.iter().enumerate().skip(1) {
                match line["kind"].as_str().unwrap() {
                    "reset" => det.reset(&ram(line)),
                    _ => det.detect(&ram(line)),
                }
                let want: Vec<Option<GameObject>> = line["objects"].as_array().unwrap().iter().map(expected).collect();
                let got = det.slots();
                let want = &want[..got.len()];
                for (slot, (g, w)) in got.iter().zip(want).enumerate() {
                    assert_eq!(g, w, "{} line {} (hud {hud}) slot {slot}", path.display(), n + 1);
                }
                steps += 1;
            }
        }
    }
    assert!(steps > 12000, "{steps} detections compared");
}

#[test]
fn fixtures_cover_the_behaviours_that_matter() {
    // The scripted runs reach the goals; the long Seaquest run meets submarines and torpedoes.
    let seen = |file: &str, pred: &dyn Fn(&Value) -> bool| {
        let path = fixtures().into_iter().find(|p| p.to_string_lossy().contains(file)).unwrap();
        lines(&path).iter().skip(1).any(pred)
    };
    assert!(seen("kangaroo_scripted_child", &|l| l["ram"][16] == 0), "the child is reached");
    assert!(seen("seaquest_scripted_rescue", &|l| l["ram"][62] == 6 && l["ram"][97] == 13), "six divers surfaced");
    assert!(seen("seaquest_random_long", &|l| l["objects"].as_array().unwrap().iter().any(|o| o[0] == "Submarine")));
    assert!(seen("seaquest_random_long", &|l| l["objects"].as_array().unwrap().iter().any(|o| o[0] == "EnemyMissile")));
}

#[test]
fn state_rows_follow_the_game_layout() {
    use groundrl::config::Config;
    use groundrl::objects::state_rows;
    let row = |s: &[f32], r: usize| s[r * 4..r * 4 + 4].to_vec();
    // Kangaroo, first detection of random_s0: the player at (23, 148, 8, 24) facing E.
    let config = Config::builtin("kangaroo").unwrap();
    let k = lines(&fixtures().into_iter().find(|p| p.to_string_lossy().contains("kangaroo_random_s0")).unwrap());
    let mut det = Game::Kangaroo.detector(false);
    det.reset(&ram(&k[1]));
    let s = state_rows(det.slots(), &config.layout);
    assert_eq!(s.len(), 40 * 4);
    assert_eq!(row(&s, 0), vec![1.0, 27.0, 160.0, 4.0]);
    // Level-0 ladders in rows 14–16 (centres of 8×35 boxes), none in 17–19; platforms from row 20.
    assert_eq!(row(&s, 14), vec![1.0, 136.0, 149.5, 0.0]);
    assert_eq!(row(&s, 15), vec![1.0, 24.0, 102.5, 0.0]);
    assert_eq!(row(&s, 17), vec![0.0; 4]);
    assert_eq!(row(&s, 20), vec![1.0, 80.0, 174.0, 0.0]);
    // Seaquest: the oxygen bar carries its value as the fourth feature.
    let config = Config::builtin("seaquest").unwrap();
    let sq = lines(&fixtures().into_iter().find(|p| p.to_string_lossy().contains("seaquest_random_s0")).unwrap());
    let mut det = Game::Seaquest.detector(false);
    for (i, l) in sq.iter().enumerate().skip(1) {
        if i == 1 { det.reset(&ram(l)) } else { det.detect(&ram(l)) }
        if det.slots()[35].is_some() {
            break;
        }
    }
    let s = state_rows(det.slots(), &config.layout);
    let oxygen = config.layout.category("oxygen_bar").unwrap().offset;
    let bar = det.slots()[35].as_ref().expect("the oxygen bar appears");
    assert_eq!(row(&s, oxygen), vec![1.0, bar.x as f32 + bar.w as f32 / 2.0, 172.5, bar.value.unwrap() as f32]);
}
