//! The checkpoint decoder (`scenes::runner::checkpoint::decode`) and what
//! `--resume` checks of a decoded checkpoint (`scenes::runner::check_checkpoint`)
//! on arbitrary bytes, for the three scenes.
//!
//! Random bytes never pass the checksum, so an input is read two ways:
//!
//! * as a file, unchanged, by each scene: the header, the checksum and (for
//!   the unchecked version-1 header of `soot restructure`) the payload. A
//!   real checkpoint seeds the corpus as it is;
//! * unless it starts with a scene's magic: as a bincode payload behind one
//!   byte that chooses the scene (its value modulo 3: restructure, deposit,
//!   indent), sealed with that scene's header and checksum
//!   (`checkpoint::seal`) and decoded as a file. A real checkpoint without
//!   its 8-byte magic and 8-byte checksum, behind that byte, is such a seed.
//!
//! Whatever comes back must hold: an error, of the decoder or of the checks,
//! is one line that starts with the file's name (`run/checkpoint.bin: `), an
//! input error; a checkpoint that passes the checks encodes again
//! (`checkpoint::encode`) to the bytes it was read from, or to fewer where
//! an integer was written longer than it needs (bincode reads a varint in
//! any of its widths), and that encoding decodes, passes the checks and
//! encodes to itself.

use scenes::deposit::Deposit;
use scenes::indent::Indent;
use scenes::restructure::Restructure;
use scenes::runner::checkpoint::{decode, encode, seal};
use scenes::runner::{check_checkpoint, Recipe};
use std::path::Path;

/// The name of the file in messages.
pub const PATH: &str = "run/checkpoint.bin";

/// The magics a file may start with: each scene's, and the unchecked
/// version 1 of `soot restructure`.
pub fn magics() -> [&'static [u8; 8]; 4] {
    [
        Restructure::MAGIC,
        Restructure::MAGIC_UNCHECKED.unwrap(),
        Deposit::MAGIC,
        Indent::MAGIC,
    ]
}

fn error(what: &str, e: &str) {
    assert!(!e.contains('\n'), "{what}: {e:?}");
    assert!(
        e.starts_with(&format!("{PATH}: ")),
        "{what}: names no file: {e}"
    );
}

/// What `R` makes of the file `bytes`: whether it decoded and passed the checks.
pub fn check_file<R: Recipe>(bytes: &[u8]) -> Result<(), String> {
    let path = Path::new(PATH);
    let ck = decode::<R>(bytes, path).inspect_err(|e| error(R::NAME, e))?;
    check_checkpoint::<R>(&ck, path).map_err(|e| {
        assert!(e.is_input(), "{}: {e}", R::NAME);
        error(R::NAME, e.message());
        e.message().to_string()
    })?;
    let re = encode::<R>(&ck).unwrap_or_else(|e| panic!("{}: cannot encode: {e}", R::NAME));
    // The payloads: a version-1 file has no checksum.
    let (payload, again) = (&bytes[8..], &re[8..re.len() - 8]);
    let payload = if bytes.starts_with(R::MAGIC) {
        &payload[..payload.len() - 8]
    } else {
        payload
    };
    assert!(again.len() <= payload.len(), "{}: encodes longer", R::NAME);
    if again.len() == payload.len() {
        assert!(again == payload, "{}: encodes to other bytes", R::NAME);
    }
    let ck2 = decode::<R>(&re, path).unwrap_or_else(|e| panic!("{}: {e}", R::NAME));
    check_checkpoint::<R>(&ck2, path).unwrap_or_else(|e| panic!("{}: {e}", R::NAME));
    let re2 = encode::<R>(&ck2).unwrap();
    assert!(re2 == re, "{}: a second encoding differs", R::NAME);
    Ok(())
}

/// The scene a payload's first byte chooses.
pub fn scene(b: u8) -> &'static str {
    [Restructure::NAME, Deposit::NAME, Indent::NAME][b as usize % 3]
}

/// One input, as a file for every scene and (unless it starts with a magic)
/// as a sealed payload for the scene its first byte chooses (panics when a
/// property fails).
pub fn check(data: &[u8]) {
    let _ = check_file::<Restructure>(data);
    let _ = check_file::<Deposit>(data);
    let _ = check_file::<Indent>(data);
    if magics().iter().any(|m| data.starts_with(&m[..])) {
        return;
    }
    let _ = check_payload(data);
}

/// An input as a sealed payload (its first byte chooses the scene): what
/// the scene makes of it, or `None` for the empty input.
pub fn check_payload(data: &[u8]) -> Option<Result<(), String>> {
    let (&b, payload) = data.split_first()?;
    Some(match b % 3 {
        0 => check_file::<Restructure>(&seal::<Restructure>(payload)),
        1 => check_file::<Deposit>(&seal::<Deposit>(payload)),
        _ => check_file::<Indent>(&seal::<Indent>(payload)),
    })
}
