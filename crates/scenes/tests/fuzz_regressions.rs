//! The inputs of the fuzz targets `config_toml` and `checkpoint_decode` on
//! the stable toolchain (docs/fuzzing.md).
//!
//! `tests/data/fuzz/` holds, per target, the seeds (the reference parameter
//! file, `--print-config` outputs and small hand-made files; checkpoints of
//! tiny runs of each scene, as files and as payloads), the minimized corpus
//! (`cargo fuzz cmin`) and the inputs that found a bug (`regressions/`).
//! Every one goes through the very checks the fuzzer ran
//! (`fuzz/src/config.rs` and `fuzz/src/checkpoint.rs`, included below); each
//! input that found a bug also gets the error it must now give.

#[path = "../../../fuzz/src/checkpoint.rs"]
#[allow(dead_code)]
mod checkpoint_harness;
#[path = "../../../fuzz/src/config.rs"]
#[allow(dead_code)]
mod config_harness;

use scenes::deposit::Deposit;
use scenes::indent::Indent;
use scenes::restructure::Restructure;
use scenes::runner::checkpoint::{decode, encode};
use scenes::runner::{check_checkpoint, Recipe};
use std::path::{Path, PathBuf};

/// The fuzzers' largest input of these targets (`max_len` in
/// fuzz/targets.sh): it bounds the work of each check.
const MAX_LEN: usize = 8192;

fn data(kind: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(kind)
        .join(target)
}

fn files(kind: &str, target: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(data(kind, target)) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = dir.map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

/// Every committed input of `target` through `check` (which panics, with
/// the input's name, when a property fails); how many there were.
fn run_all(target: &str, check: fn(&[u8])) -> usize {
    let mut n = 0;
    for kind in ["seeds", "corpus", "regressions"] {
        for f in files(kind, target) {
            let bytes = std::fs::read(&f).unwrap();
            assert!(
                bytes.len() <= MAX_LEN,
                "{}: {} bytes",
                f.display(),
                bytes.len()
            );
            std::panic::catch_unwind(|| check(&bytes))
                .unwrap_or_else(|_| panic!("{} fails the fuzz checks", f.display()));
            n += 1;
        }
    }
    assert!(n >= 3, "{target}: only {n} inputs");
    n
}

#[test]
fn every_committed_configuration_passes_the_fuzz_checks() {
    let n = run_all("config_toml", config_harness::check);
    eprintln!("{n} configurations checked");
}

#[test]
fn every_committed_checkpoint_input_passes_the_fuzz_checks() {
    let n = run_all("checkpoint_decode", checkpoint_harness::check);
    eprintln!("{n} checkpoint inputs checked");
}

/// The seeds are real checkpoints of each scene: each decodes and passes
/// the checks as a file and as a sealed payload, so that the decoder's
/// limit refuses none of them.
#[test]
fn the_real_checkpoints_decode_and_pass_the_checks() {
    let mut n = 0;
    for f in files("seeds", "checkpoint_decode") {
        let bytes = std::fs::read(&f).unwrap();
        let name = f.file_name().unwrap().to_str().unwrap();
        let r = if name.ends_with(".payload") {
            checkpoint_harness::check_payload(&bytes).unwrap()
        } else if bytes.starts_with(b"SOOTRCK") {
            // Version 2, or the unchecked version 1.
            checkpoint_harness::check_file::<Restructure>(&bytes)
        } else if bytes.starts_with(Deposit::MAGIC) {
            checkpoint_harness::check_file::<Deposit>(&bytes)
        } else {
            checkpoint_harness::check_file::<Indent>(&bytes)
        };
        r.unwrap_or_else(|e| panic!("{name}: {e}"));
        n += 1;
    }
    assert!(n >= 12, "{n} seeds");
}

/// The regression input `regressions/TARGET/NAME`.
fn regression(target: &str, name: &str) -> Vec<u8> {
    std::fs::read(data("regressions", target).join(name)).unwrap()
}

/// What the checkpoint checks make of the regression payload `name`.
fn checkpoint_error(name: &str) -> String {
    let bytes = regression("checkpoint_decode", name);
    checkpoint_harness::check_payload(&bytes)
        .unwrap()
        .unwrap_err()
}

/// A TOML error was printed on several lines (the line of the file under a
/// caret); it is one line now that names the file, the line and the column.
/// The fuzzer's first input (a hand-made seed) found it.
#[test]
fn a_toml_error_is_one_line_with_its_place() {
    let text = regression("config_toml", "parse_error_on_one_line");
    let text = std::str::from_utf8(&text).unwrap();
    let path = Path::new(config_harness::PATH);
    let e = scenes::restructure::parse_toml(text, path).unwrap_err();
    assert_eq!(
        e,
        "runs/fuzz.toml:1:15: invalid configuration: invalid table header; expected `.`, `]` \
         (in `[restructuring`)"
    );
    assert_eq!(scenes::deposit::parse_toml(text, path).unwrap_err(), e);
    assert_eq!(scenes::indent::parse_toml(text, path).unwrap_err(), e);
    // An unknown key keeps its place, and a key of a reference section
    // (the table is rewritten: no place) its name.
    let e = scenes::restructure::parse_toml("[restructuring]\ndtt = 1e-15\n", path).unwrap_err();
    assert!(
        e.starts_with("runs/fuzz.toml:2:1: invalid configuration: unknown field `dtt`")
            && e.ends_with(" (in `dtt = 1e-15`)"),
        "{e}"
    );
    // A type error names the key only in the quoted line; a long line is cut.
    let e = scenes::restructure::parse_toml("[capillary]\npsi = \"strong\"\n", path).unwrap_err();
    assert_eq!(
        e,
        "runs/fuzz.toml:2:7: invalid configuration: invalid type: string \"strong\", \
         expected f64 (in `psi = \"strong\"`)"
    );
    let long = format!("[capillary]\r\npsi = \"{}\"\r\n", "x".repeat(100));
    let e = scenes::restructure::parse_toml(&long, path).unwrap_err();
    assert!(
        e.ends_with(&format!("(in `psi = \"{}...`)", "x".repeat(53))),
        "{e}"
    );
    let e =
        scenes::deposit::parse_toml("[deposition]\nsubstrate_z = 0\nddt = 1\n", path).unwrap_err();
    assert!(
        e.starts_with("runs/fuzz.toml: invalid configuration: unknown field `ddt`")
            && e.ends_with("; in `deposition`"),
        "{e}"
    );
    // And so inside a checkpoint, whose line is one of its configuration.
    let e = checkpoint_error("config_parse_error_on_one_line");
    assert_eq!(
        e,
        "run/checkpoint.bin: configuration inside the checkpoint is invalid: line 1, column 16: \
         invalid table header; expected `.`, `]` (in `[restructuring`)"
    );
}

/// A length prefix beyond the payload made bincode allocate that many bytes
/// before reading them: 2^64 - 1 overflowed the capacity (a panic), 4 GiB
/// was allocated, and the fuzzer's input, a mutation of an indentation's
/// checkpoint, asked for 727 MB. The decoder's limit follows the payload's
/// size now and refuses the length first.
#[test]
fn a_length_beyond_the_payload_is_refused_before_it_is_allocated() {
    for (name, n) in [
        ("string_length_beyond_the_file", 9),
        ("string_length_of_4_gib", 9),
        ("string_length_beyond_the_file.as_found", 3759),
    ] {
        assert_eq!(
            checkpoint_error(name),
            format!(
                "run/checkpoint.bin: corrupt checkpoint: it declares more data than its {n} bytes hold"
            ),
            "{name}"
        );
    }
}

/// A checkpoint whose configuration held a value its models refuse
/// (`vdw.h0 = 0`) was refused without the file's name; the fuzzer found it
/// by changing one digit of an indentation's configuration. `resolve` now
/// refuses the value itself, and the message still names the file.
#[test]
fn a_scene_that_cannot_be_rebuilt_is_refused_with_the_file_name() {
    let expected = "run/checkpoint.bin: vdw.h0 = 0: must be finite and > 0";
    assert_eq!(checkpoint_error("model_refuses_a_resolved_value"), expected);
    assert_eq!(
        checkpoint_error("model_refuses_a_resolved_value.as_found"),
        expected
    );
}

/// A bond to a particle the checkpoint does not have was refused with a
/// message that blamed the Verlet radius (every error of the scene's
/// construction did); found by review of the fuzzer's messages.
#[test]
fn a_bond_to_a_missing_particle_is_not_blamed_on_the_verlet_radius() {
    let seed =
        std::fs::read(data("seeds", "checkpoint_decode").join("restructure_n6_necks.bin")).unwrap();
    let path = Path::new(checkpoint_harness::PATH);
    let mut ck = decode::<Restructure>(&seed, path).unwrap();
    assert!(!ck.scene.bonds.is_empty());
    ck.scene.bonds.pairs[0] = [0, 99];
    let bytes = encode::<Restructure>(&ck).unwrap();
    let ck = decode::<Restructure>(&bytes, path).unwrap();
    let e = check_checkpoint::<Restructure>(&ck, path).unwrap_err();
    assert_eq!(
        e.message(),
        "run/checkpoint.bin: cannot rebuild the checkpoint's scene: cannot build the scene: \
         bond 0 (0, 99) is invalid: refers to a missing particle or to itself"
    );
}

/// The decoder's limit refuses no real payload: it is 8 times the payload
/// at least, and a payload claims no more (the largest ratio is a one-byte
/// varint read as a u64). Encoded state of every kind, at the sizes of a
/// large run, decodes.
#[test]
fn the_decoder_limit_admits_checkpoints_of_any_size() {
    let seed =
        std::fs::read(data("seeds", "checkpoint_decode").join("restructure_n10.bin")).unwrap();
    let path = Path::new(checkpoint_harness::PATH);
    let mut ck = decode::<Restructure>(&seed, path).unwrap();
    // A million time-series rows of small integers (mostly one-byte
    // varints), well past the 1-MiB class of the limit.
    let row = ck.progress.rows[0];
    ck.progress.rows = vec![row; 1_000_000];
    let bytes = encode::<Restructure>(&ck).unwrap();
    assert!(bytes.len() > 1 << 24, "{}", bytes.len());
    let back = decode::<Restructure>(&bytes, path).unwrap();
    assert_eq!(back.progress.rows.len(), 1_000_000);
}

/// A configuration that `resolve` accepts must print as TOML (its
/// `config.toml`, `--print-config`, the checkpoint's copy), which the
/// round trip of `config_toml` checks. TOML holds no integer above
/// `i64::MAX` and no path that is not UTF-8, and a flag may give either:
/// `soot restructure --samples 18446744073709551615 --print-config` and
/// `--aggregate` of a non-UTF-8 name panicked in `to_toml`. Found by review
/// of that property (a TOML file cannot give them); `resolve` names them now.
#[test]
fn resolve_refuses_what_toml_cannot_print() {
    use std::os::unix::ffi::OsStrExt;
    let bad = PathBuf::from(std::ffi::OsStr::from_bytes(b"/tmp/\xff.csv"));
    let big = i64::MAX as u64 + 1;
    let limit = "must be at most 9223372036854775807 (TOML integers are signed 64-bit)";
    let mut c = scenes::restructure::Config::default();
    c.output.samples = u64::MAX;
    let e = c.resolve().unwrap_err();
    assert_eq!(e, format!("output.samples = {}: {limit}", u64::MAX));
    let mut c = scenes::restructure::Config::default();
    c.guard.every = big;
    assert!(c.resolve().unwrap_err().starts_with("guard.every = "));
    let mut c = scenes::deposit::Config::default();
    c.output.checkpoint_every = big;
    assert!(c
        .resolve()
        .unwrap_err()
        .starts_with("output.checkpoint_every = "));
    let mut c = scenes::deposit::Config::default();
    c.aggregate.file = Some(bad.clone());
    assert_eq!(
        c.resolve().unwrap_err(),
        "aggregate.file = /tmp/\u{fffd}.csv: not UTF-8, which a configuration file (TOML) cannot hold"
    );
    let mut c = scenes::indent::Config::default();
    c.indentation.force_samples = u64::MAX;
    assert!(c
        .resolve()
        .unwrap_err()
        .starts_with("indentation.force_samples = "));
    let mut c = scenes::indent::Config::default();
    c.indentation.deposited = Some(bad);
    assert!(c
        .resolve()
        .unwrap_err()
        .starts_with("indentation.deposited = "));
    let mut c = scenes::indent::Config::default();
    c.indentation.tip_particle = Some(usize::MAX);
    c.aggregate.file = Some("a.csv".into());
    assert!(c
        .resolve()
        .unwrap_err()
        .starts_with("indentation.tip_particle = "));
    // The largest that TOML holds prints and reads back.
    let mut c = scenes::restructure::Config::default();
    c.output.vtk_every = i64::MAX as u64;
    let c = c.resolve().unwrap();
    let back: scenes::restructure::Config = toml::from_str(&c.to_toml()).unwrap();
    assert_eq!(back, c);
}

/// A checkpoint whose forces (or torques, or orientations) were not finite
/// passed the checks: a resumed run starts its first step from the saved
/// forces, so it stopped at once with the guard blaming the time step (and
/// an orientation fed NaN to the VTK snapshots). Found by review of what
/// `Particles::check` leaves out; such a state is damaged now.
#[test]
fn a_checkpoint_with_a_non_finite_force_is_damaged() {
    let seed = std::fs::read(data("seeds", "checkpoint_decode").join("deposit_n4.bin")).unwrap();
    let path = Path::new(checkpoint_harness::PATH);
    let ck = decode::<Deposit>(&seed, path).unwrap();
    check_checkpoint::<Deposit>(&ck, path).unwrap();
    let mut bad = ck.clone();
    bad.particles.force[3].z = f64::NAN;
    assert!(bad.scene.forces_valid);
    let e = check_checkpoint::<Deposit>(&bad, path).unwrap_err();
    assert_eq!(
        e.message(),
        "run/checkpoint.bin: damaged checkpoint: particle 3: force = NaN is invalid (not finite)"
    );
    let mut bad = ck;
    bad.particles.torque[1].x = f64::INFINITY;
    let e = check_checkpoint::<Deposit>(&bad, path).unwrap_err();
    assert!(e.message().contains("particle 1: torque = inf"), "{e}");
}
