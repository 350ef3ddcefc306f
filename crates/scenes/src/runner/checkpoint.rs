//! Checkpoints: everything a run needs to continue bit-identically, as
//! bincode behind the scene's magic header ([`Recipe::MAGIC`]) and followed
//! by the FNV-1a hash of the payload (8 bytes, little endian), so that a
//! damaged file is refused even where it still decodes. The configuration
//! travels as its TOML text (the same text `--print-config` prints), so the
//! models are rebuilt from it. The payload is the runner's part (particles,
//! pair state, progress) followed by the scene's own state; a scene whose
//! state is empty (`()`) adds no bytes.

use super::Recipe;
use crate::output::{Morph, Snapshot};
use dem_core::{Particles, SceneState};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// 64-bit FNV-1a: any one changed byte changes it.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// File name of the checkpoint inside the output directory.
pub const FILE: &str = "checkpoint.bin";

/// Where the aggregate came from (for the summary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// `generated` or `file`.
    pub kind: String,
    /// Human-readable details (generator parameters, or file and detected format).
    pub detail: String,
}

/// Progress of a run besides the particle and scene state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress<Row> {
    /// Time-series rows recorded so far.
    pub rows: Vec<Row>,
    /// Morphology at t = 0.
    pub initial: Morph,
    /// Index of the next time-series sample (0..=samples).
    pub next_sample: u64,
    /// VTK snapshots written so far.
    pub snapshots: Vec<Snapshot>,
    /// Wall time of earlier invocations, s.
    pub wall_seconds: f64,
    /// Neck candidates (touching pairs) found at the start.
    pub neck_candidates: usize,
    /// Necks created at the start.
    pub necks: usize,
    /// Aggregate source.
    pub source: Source,
    /// Whether the time step was accepted with `--force` above the critical one.
    pub forced: bool,
}

/// A saved run of the scene `R`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Checkpoint<R: Recipe> {
    /// The resolved configuration as TOML.
    pub config_toml: String,
    /// Particle state.
    pub particles: Particles,
    /// Interaction state (time, step, neighbour list, histories, bonds).
    pub scene: SceneState,
    /// Outputs so far.
    pub progress: Progress<R::Row>,
    /// The scene's own state.
    pub state: R::State,
}

/// Encode a checkpoint.
pub fn encode<R: Recipe>(ck: &Checkpoint<R>) -> Result<Vec<u8>, String> {
    let payload = bincode::serde::encode_to_vec(ck, bincode::config::standard())
        .map_err(|e| format!("cannot encode checkpoint: {e}"))?;
    Ok(seal::<R>(&payload))
}

/// A checkpoint file of the scene `R` around the bincode `payload`: the
/// magic header, the payload and its checksum.
pub fn seal<R: Recipe>(payload: &[u8]) -> Vec<u8> {
    let mut out = R::MAGIC.to_vec();
    out.extend_from_slice(payload);
    out.extend_from_slice(&fnv1a(payload).to_le_bytes());
    out
}

/// Decode the bincode `payload` within a memory budget that follows its
/// size. bincode allocates a string (or byte vector) of the length its
/// prefix says before it reads the bytes, so that a forged length of a few
/// bytes asked for gigabytes (or overflowed the capacity: a panic); with a
/// limit it counts what each value claims and refuses a claim beyond it
/// first. A value never claims more than 8 bytes per byte it is read from
/// (a one-byte varint decodes to a `u64`), so no payload is refused by a
/// limit of 8 times its size: the limit is the first of 1 MiB, 16 MiB, ...,
/// 1 TiB above that, and what a payload of `n` bytes can make the decoder
/// allocate is at most 128 n (1 MiB for the smallest).
fn decode_payload<R: Recipe>(
    payload: &[u8],
) -> Result<(Checkpoint<R>, usize), bincode::error::DecodeError> {
    let claim = payload.len().saturating_mul(8);
    macro_rules! within {
        ($($limit:expr),*) => {
            $(
                if claim <= $limit {
                    let config = bincode::config::standard().with_limit::<{ $limit }>();
                    return bincode::serde::decode_from_slice(payload, config);
                }
            )*
        };
    }
    within!(
        class(20),
        class(24),
        class(28),
        class(32),
        class(36),
        class(40)
    );
    Err(bincode::error::DecodeError::LimitExceeded)
}

/// 2^`shift` bytes, or the most a `usize` holds (on a 32-bit target).
const fn class(shift: u32) -> usize {
    if shift < usize::BITS {
        1 << shift
    } else {
        usize::MAX
    }
}

/// Decode a checkpoint; `name` is used in errors.
pub fn decode<R: Recipe>(bytes: &[u8], name: &Path) -> Result<Checkpoint<R>, String> {
    let head = bytes.get(..R::MAGIC.len());
    let payload = if head == Some(&R::MAGIC[..]) {
        let body = &bytes[R::MAGIC.len()..];
        if body.len() < 8 {
            return Err(format!(
                "{}: corrupt checkpoint (truncated)",
                name.display()
            ));
        }
        let (payload, sum) = body.split_at(body.len() - 8);
        if fnv1a(payload).to_le_bytes() != sum {
            return Err(format!(
                "{}: damaged checkpoint (its checksum does not match its contents)",
                name.display()
            ));
        }
        payload
    } else if let Some(v1) = R::MAGIC_UNCHECKED.filter(|m| head == Some(&m[..])) {
        &bytes[v1.len()..]
    } else {
        return Err(format!(
            "{}: not a `soot {}` checkpoint (or from an incompatible version)",
            name.display(),
            R::NAME
        ));
    };
    let (ck, used): (Checkpoint<R>, usize) = decode_payload(payload).map_err(|e| match e {
        bincode::error::DecodeError::LimitExceeded => format!(
            "{}: corrupt checkpoint: it declares more data than its {} bytes hold",
            name.display(),
            payload.len()
        ),
        e => format!(
            "{}: corrupt or incompatible checkpoint: {e}",
            name.display()
        ),
    })?;
    if used != payload.len() {
        return Err(format!(
            "{}: corrupt checkpoint ({} trailing bytes)",
            name.display(),
            payload.len() - used
        ));
    }
    Ok(ck)
}

/// Read and decode the checkpoint of the run in `dir`; errors name the file.
pub fn load<R: Recipe>(dir: &Path) -> Result<Checkpoint<R>, String> {
    let path = dir.join(FILE);
    if !path.exists() {
        // A run that completed without checkpoints has its summary only.
        if let Some(s) = crate::ensemble::member_summary(dir) {
            let how = if s.stop.complete {
                "it is complete"
            } else {
                "it stopped without one"
            };
            return Err(format!(
                "{}: no {FILE} to resume from: {how} ({}, step {}; see summary.json)",
                dir.display(),
                s.stop.reason,
                s.steps
            ));
        }
    }
    let bytes = std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    decode::<R>(&bytes, &path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::restructure::Restructure;
    use dem_core::{Inertia, Vec3};
    type Ck = Checkpoint<Restructure>;

    #[test]
    fn round_trip_and_rejects_garbage() {
        let p = Particles::new(
            vec![Vec3::zeros(), Vec3::new(3e-8, 0.0, 0.0)],
            vec![14e-9; 2],
            1700.0,
            Inertia::Solid,
        )
        .unwrap();
        let scene =
            dem_core::Scene::new(vec![], dem_core::BondList::default(), 7e-8, 20, &p).unwrap();
        let m = Morph {
            coordination_number: 0.0,
            convexity_3d: 0.5,
            convexity_2d: 0.6,
            radius_of_gyration: 1.5e-8,
        };
        let ck: Ck = Checkpoint {
            config_toml: "[restructuring]\n".into(),
            particles: p,
            scene: scene.state.clone(),
            progress: Progress {
                rows: vec![],
                initial: m,
                next_sample: 1,
                snapshots: vec![],
                wall_seconds: 1.0,
                neck_candidates: 0,
                necks: 0,
                source: Source {
                    kind: "generated".into(),
                    detail: String::new(),
                },
                forced: false,
            },
            state: (),
        };
        let bytes = encode(&ck).unwrap();
        // Scratch fields (the dashpot velocities) are not saved: compare what is.
        let back: Ck = decode(&bytes, Path::new("c")).unwrap();
        assert_eq!(encode(&back).unwrap(), bytes);
        assert_eq!(
            (back.particles.pos, back.scene, back.progress),
            (
                ck.particles.pos.clone(),
                ck.scene.clone(),
                ck.progress.clone()
            )
        );
        assert!(decode::<Restructure>(b"hello", Path::new("c"))
            .unwrap_err()
            .contains("not a"));
        assert!(
            decode::<Restructure>(&bytes[..bytes.len() - 3], Path::new("c"))
                .unwrap_err()
                .contains("damaged")
        );
        // One changed byte anywhere after the header, even inside a float
        // that would still decode, is refused by the checksum.
        for k in [
            Restructure::MAGIC.len(),
            bytes.len() / 2,
            bytes.len() - 9,
            bytes.len() - 1,
        ] {
            let mut bad = bytes.clone();
            bad[k] ^= 0x10;
            let e = decode::<Restructure>(&bad, Path::new("c")).unwrap_err();
            assert!(e.contains("checksum"), "byte {k}: {e}");
        }
        // Version 1 files (no checksum) are still read.
        let mut v1 = Restructure::MAGIC_UNCHECKED.unwrap().to_vec();
        v1.extend_from_slice(&bytes[Restructure::MAGIC.len()..bytes.len() - 8]);
        assert_eq!(
            decode::<Restructure>(&v1, Path::new("c")).unwrap().scene,
            ck.scene
        );
    }
}
