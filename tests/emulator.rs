//! The emulator bridge on the real ROMs (ale-py 0.12.1). The Python side is provisioned by the
//! test run itself, as by the program (set GROUNDRL_VENV to use an existing environment).

use groundrl::emulator::{Emulator, EmulatorSettings};

#[test]
fn kangaroo_and_seaquest_run_on_the_real_roms() {
    let mut k = Emulator::new("kangaroo", &EmulatorSettings::default(), 0).expect("the emulator starts (provisioning the Python side if needed)");
    let ram = k.ram().unwrap();
    // The kangaroo starts on the bottom floor (row 18) at x byte 8 (reference/atari-objects.md §3.4).
    assert_eq!((ram[16], ram[17]), (18, 8));
    let mut reward = 0;
    for _ in 0..200 {
        reward += k.act(3).unwrap(); // RIGHT
    }
    assert!(k.ram().unwrap()[17] > 8, "walking right moves the kangaroo");
    assert!(reward >= 0);
    assert!(!k.game_over().unwrap() && !k.truncated().unwrap());
    assert_eq!(k.screen_grayscale().unwrap().len(), 210 * 160);
    k.set_ram(16, 12).unwrap();
    assert_eq!(k.ram().unwrap()[16], 12);

    let mut s = Emulator::new("seaquest", &EmulatorSettings::default(), 1).unwrap();
    assert_eq!(s.ram().unwrap()[102], 0, "oxygen fills up after the start");
    for _ in 0..100 {
        s.act(0).unwrap();
    }
    assert!(s.ram().unwrap()[102] > 0);
    assert!(s.act(18).is_err(), "an action outside 0–17 is refused");
    assert!(Emulator::new("no_such_game", &EmulatorSettings::default(), 0).unwrap_err().to_string().contains("no ROM named 'no_such_game'"));
}

#[test]
fn seeding_is_reproducible() {
    let run = |seed| {
        let mut e = Emulator::new("kangaroo", &EmulatorSettings::default(), seed).unwrap();
        for i in 0..300 {
            e.act([3, 4, 2, 1][i % 4]).unwrap();
        }
        e.ram().unwrap()
    };
    assert_eq!(run(5), run(5));
}

/// Replays the actions of a recorded plain OCAtari run (ALE v5: 4 frames per step, sticky
/// actions per frame, seeded like gymnasium) and checks that the RAM matches at every step.
fn replay(fixture: &str, game: &str) {
    use std::io::BufRead;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/objects").join(fixture);
    let f = flate2::read::GzDecoder::new(std::fs::File::open(&path).unwrap());
    let lines: Vec<serde_json::Value> = std::io::BufReader::new(f).lines().map(|l| serde_json::from_str(&l.unwrap()).unwrap()).collect();
    let seed = lines[0]["seed"].as_u64().unwrap();
    let mut emu = Emulator::new(game, &EmulatorSettings::default(), seed).unwrap();
    let mut first = true;
    for (n, line) in lines.iter().enumerate().skip(1) {
        match line["kind"].as_str().unwrap() {
            "reset" if first => first = false,
            "reset" => emu.reset(None).unwrap(),
            _ => {
                let a = line["action"].as_u64().unwrap() as usize;
                let mut reward = 0;
                for _ in 0..4 {
                    reward += emu.act(a).unwrap();
                }
                assert_eq!(reward as f64, line["reward"].as_f64().unwrap(), "{fixture} line {}: reward", n + 1);
            }
        }
        let want: Vec<u8> = line["ram"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap() as u8).collect();
        assert_eq!(emu.ram().unwrap().to_vec(), want, "{fixture} line {}: RAM", n + 1);
    }
}

#[test]
fn stepping_reproduces_recorded_ocatari_runs() {
    replay("kangaroo_random_s0.jsonl.gz", "kangaroo");
    replay("seaquest_random_s1.jsonl.gz", "seaquest");
}
