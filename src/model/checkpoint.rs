//! Sealed checkpoint files: a JSON body and the SHA-256 of its exact text, written last.
//!
//! ```text
//! {"format":"foamgrowth-checkpoint/5","numerics_revision":"…","body":{ ... },"sha256":"9f86d0…"}
//! ```
//!
//! The numerics revision ([`crate::model::NUMERICS_REVISION`]) is recorded and sealed with
//! the body (the digest covers both): a checkpoint written by other numerics — or by a
//! version that did not record them — is refused, naming both revisions, so a resumed run
//! (and `foamgrowth paper`, which continues its runs from their checkpoints) never finishes
//! with one program's numbers under another's name.
//!
//! A checkpoint is the one file a run reads back and trusts, so it must not be taken
//! as read: a file cut short by a crash, damaged on disk or edited by hand has to be
//! refused, not resumed from. The digest covers the body byte for byte (the reader
//! hashes the raw text of `body`, not a re-serialization), and it is the last thing in
//! the file, so a truncated file never carries a digest that matches. The file is
//! written to `<path>.tmp` and renamed over `path`, so a crash while writing leaves the
//! previous checkpoint intact.
//!
//! The digest only proves that the file is what a run wrote. Whether the state in it is
//! one that run could have reached is the model's question: the hex model checks its
//! invariants and its bookkeeping before it uses a checkpoint (`hex::checkpoint`).

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The `format` of a sealed checkpoint.
pub const FORMAT: &str = "foamgrowth-checkpoint/5";

/// Why a checkpoint cannot be used. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read.
    #[error("reading `{}`: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not a sealed checkpoint: not JSON, cut short, or another format.
    #[error("`{}` is not a foamgrowth checkpoint ({why}); it may be truncated", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The digest does not match the body: the file was damaged or edited.
    #[error("`{}` fails its integrity check (SHA-256 of the body differs from the one recorded): the file was damaged or edited", path.display())]
    Checksum {
        /// The file.
        path: PathBuf,
    },
    /// The body is intact but not a checkpoint of this model and version.
    #[error("`{}`: {why}", path.display())]
    Body {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

fn hex_digest(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The digest that seals `body` written by numerics `revision`: both are covered.
fn seal_digest(revision: &str, body: &str) -> String {
    hex_digest(format!("{revision}\n{body}").as_bytes())
}

/// The sealed text of `body`, recording this program's numerics revision
/// ([`crate::model::NUMERICS_REVISION`]).
pub fn seal<T: Serialize>(body: &T) -> serde_json::Result<String> {
    seal_with_revision(body, crate::model::NUMERICS_REVISION)
}

fn seal_with_revision<T: Serialize>(body: &T, revision: &str) -> serde_json::Result<String> {
    let text = serde_json::to_string(body)?;
    let digest = seal_digest(revision, &text);
    let revision = serde_json::to_string(revision)?;
    Ok(format!(
        "{{\"format\":\"{FORMAT}\",\"numerics_revision\":{revision},\"body\":{text},\"sha256\":\"{digest}\"}}\n"
    ))
}

/// Write `body` sealed to `path`, through `<path>.tmp` and a rename; the temporary file
/// is removed if writing fails (a full disk leaves nothing behind).
pub fn write_sealed<T: Serialize>(path: &Path, body: &T) -> std::io::Result<()> {
    let text = seal(body).map_err(std::io::Error::other)?;
    crate::model::write_atomically(path, text.as_bytes())
}

/// Read a sealed body from `text` (the contents of `path`, named in errors).
pub fn unseal<T: DeserializeOwned>(path: &Path, text: &[u8]) -> Result<T, CheckpointError> {
    #[derive(serde::Deserialize)]
    struct Envelope<'a> {
        format: String,
        numerics_revision: Option<String>,
        #[serde(borrow)]
        body: &'a serde_json::value::RawValue,
        sha256: String,
    }
    let malformed = |why: String| CheckpointError::Malformed {
        path: path.to_path_buf(),
        why,
    };
    let envelope: Envelope = serde_json::from_slice(text).map_err(|e| malformed(e.to_string()))?;
    if envelope.format != FORMAT {
        return Err(malformed(format!("format `{}`, expected `{FORMAT}`", envelope.format)));
    }
    let body_error = |why: String| CheckpointError::Body {
        path: path.to_path_buf(),
        why,
    };
    // A run is continued only by the numerics that began it: a checkpoint of other numerics
    // would finish a run whose records say one thing and whose numbers are another's.
    let Some(revision) = envelope.numerics_revision else {
        return Err(body_error(format!(
            "written by a version that did not record its numerics revision; this program's is {:?}, \
             and a run is only continued by the numerics that began it (remove it, run without --resume, \
             or use --force to start again)",
            crate::model::NUMERICS_REVISION
        )));
    };
    if seal_digest(&revision, envelope.body.get()) != envelope.sha256 {
        return Err(CheckpointError::Checksum {
            path: path.to_path_buf(),
        });
    }
    if revision != crate::model::NUMERICS_REVISION {
        return Err(body_error(format!(
            "written by numerics revision {revision:?}; this program's is {:?}, and a run is only \
             continued by the numerics that began it (remove it, run without --resume, or use --force \
             to start again)",
            crate::model::NUMERICS_REVISION
        )));
    }
    serde_json::from_str(envelope.body.get()).map_err(|e| body_error(e.to_string()))
}

/// Read and unseal the checkpoint at `path`.
pub fn read_sealed<T: DeserializeOwned>(path: &Path) -> Result<T, CheckpointError> {
    let text = std::fs::read(path).map_err(|source| CheckpointError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    unseal(path, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Body {
        t: f64,
        rows: Vec<Vec<f64>>,
    }

    fn body() -> Body {
        Body {
            t: 0.1 + 0.2,
            rows: vec![vec![1.0, 2.5e-300], vec![-3.0, 1.0 / 3.0]],
        }
    }

    #[test]
    fn a_sealed_body_reads_back_exactly() {
        let text = seal(&body()).unwrap();
        let back: Body = unseal(Path::new("cp.json"), text.as_bytes()).unwrap();
        assert_eq!(back, body());
    }

    #[test]
    fn every_truncation_is_refused() {
        let text = seal(&body()).unwrap();
        for n in 0..text.trim_end().len() {
            let r: Result<Body, _> = unseal(Path::new("cp.json"), &text.as_bytes()[..n]);
            assert!(matches!(r, Err(CheckpointError::Malformed { .. })), "cut at {n}: {r:?}");
        }
    }

    #[test]
    fn a_changed_digit_fails_the_checksum() {
        let text = seal(&body()).unwrap();
        // Change each digit of the body in turn: the file stays valid JSON, the digest does not match.
        let start = text.find("\"body\":").unwrap();
        let end = text.find(",\"sha256\"").unwrap();
        let mut tried = 0;
        for (i, ch) in text
            .char_indices()
            .filter(|(i, c)| *i > start && *i < end && c.is_ascii_digit())
        {
            let mut edited = text.clone().into_bytes();
            edited[i] = if ch == '9' { b'8' } else { ch as u8 + 1 };
            let r: Result<Body, _> = unseal(Path::new("cp.json"), &edited);
            assert!(
                matches!(r, Err(CheckpointError::Checksum { .. })),
                "digit at {i}: {r:?}"
            );
            tried += 1;
        }
        assert!(tried > 10);
    }

    #[test]
    fn another_format_or_body_is_refused_with_the_reason() {
        let r: Result<Body, _> = unseal(Path::new("cp.json"), b"{\"t\": 1}");
        assert!(matches!(r, Err(CheckpointError::Malformed { .. })), "{r:?}");
        let other = seal(&serde_json::json!({"x": 1})).unwrap();
        let r: Result<Body, _> = unseal(Path::new("cp.json"), other.as_bytes());
        assert!(matches!(r, Err(CheckpointError::Body { .. })), "{r:?}");
    }

    #[test]
    fn a_checkpoint_of_other_numerics_is_refused_naming_both_revisions() {
        let text = seal_with_revision(&body(), "1999-01-01 other numerics").unwrap();
        let r: Result<Body, _> = unseal(Path::new("cp.json"), text.as_bytes());
        let Err(CheckpointError::Body { why, .. }) = r else {
            panic!("{r:?}")
        };
        assert!(
            why.contains("1999-01-01 other numerics") && why.contains(crate::model::NUMERICS_REVISION),
            "{why}"
        );
        // This program's own revision reads back.
        let ok: Body = unseal(Path::new("cp.json"), seal(&body()).unwrap().as_bytes()).unwrap();
        assert_eq!(ok, body());
        // A file without a revision (earlier versions) is refused too, and says why.
        let text = seal(&body()).unwrap();
        let start = text.find(",\"numerics_revision\"").unwrap();
        let end = text.find(",\"body\"").unwrap();
        let old = format!("{}{}", &text[..start], &text[end..]);
        let r: Result<Body, _> = unseal(Path::new("cp.json"), old.as_bytes());
        let Err(CheckpointError::Body { why, .. }) = r else {
            panic!("{r:?}")
        };
        assert!(why.contains("did not record its numerics revision"), "{why}");
        // The revision is sealed: editing it fails the checksum.
        let edited = text.replace(crate::model::NUMERICS_REVISION, "2026-12-18 edited by hand");
        let r: Result<Body, _> = unseal(Path::new("cp.json"), edited.as_bytes());
        assert!(matches!(r, Err(CheckpointError::Checksum { .. })), "{r:?}");
    }
}
