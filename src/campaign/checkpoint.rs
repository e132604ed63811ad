//! Checkpoint files of one run (issue 16): what [`crate::sim::run_phases_controlled`] saves,
//! on disk, atomically, with its build and run named and a checksum.
//!
//! Layout of `NAME.gfck`: the 8 bytes `GFCKPT01`, the payload length (u64, little-endian), its
//! CRC-32 (u32, little-endian), then the payload: a MessagePack map of the format number, the
//! crate version and commit of the build that wrote it, the run's [`RunIdentity`] and the
//! [`RunCheckpoint`] itself.
//!
//! * Writing goes to `NAME.gfck.HOST-PID.tmp`, which is flushed to disk, then the previous checkpoint
//!   becomes `NAME.prev.gfck` and the new one is renamed into place: at every moment at least one
//!   complete checkpoint exists once the first has been written.
//! * Reading tries `NAME.gfck`, then `NAME.prev.gfck`. A file that is truncated, fails its
//!   checksum or does not decode is skipped with a warning (the run continues from the other
//!   one, or from the beginning). A complete file of another build or another run is refused
//!   ([`CampaignError::CheckpointRefused`]): it is not deleted and the run does not start over it.
//!
//! Bit-identical resumption needs the very same code, so the build is identified by its commit
//! and the checksum of its executable; any other build refuses the file.

use super::error::{CampaignError, io_err};
use super::runner::RunIdentity;
use crate::sim::RunCheckpoint;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"GFCKPT01";

/// The payload's layout version.
pub const FORMAT: u32 = 1;

/// Bytes before the payload: magic, length, CRC-32.
const HEADER: usize = 8 + 8 + 4;

/// The build that writes checkpoints: the crate version, and the commit with the CRC-32 of the
/// running executable (a commit alone does not tell two builds of an edited tree apart).
fn build() -> (String, String) {
    static EXE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let exe = EXE.get_or_init(|| {
        std::env::current_exe()
            .and_then(std::fs::read)
            .map(|b| format!("{:08x}", crc32fast::hash(&b)))
            .unwrap_or_else(|_| "unknown".into())
    });
    (
        env!("CARGO_PKG_VERSION").to_string(),
        format!("{} exe {exe}", env!("GRANFLUID_GIT_COMMIT")),
    )
}

#[derive(Serialize)]
struct BodyRef<'a> {
    format: u32,
    version: String,
    commit: String,
    identity: &'a RunIdentity,
    run: &'a RunCheckpoint,
}

/// The first fields of the payload: read before the rest, so that a file of another build is
/// refused (not taken for damaged) even when its state has another shape.
#[derive(Deserialize)]
struct Header {
    format: u32,
    version: String,
    commit: String,
}

/// The payload of this build (its header already checked by [`decode`]).
#[derive(Deserialize)]
struct Body {
    identity: RunIdentity,
    run: RunCheckpoint,
}

/// The checkpoint files of one run: `NAME.gfck` and the one before it, `NAME.prev.gfck`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckpointFiles {
    /// The newest checkpoint.
    pub path: PathBuf,
}

/// A checkpoint read back.
#[derive(Debug)]
pub struct Loaded {
    /// The run's state.
    pub run: RunCheckpoint,
    /// The run it belongs to.
    pub identity: RunIdentity,
    /// The file it came from.
    pub path: PathBuf,
}

impl CheckpointFiles {
    /// The checkpoint files `stem.gfck`, `stem.prev.gfck` in `dir`.
    pub fn new(dir: &Path, stem: &str) -> Self {
        CheckpointFiles {
            path: dir.join(format!("{stem}.gfck")),
        }
    }

    /// The previous checkpoint.
    pub fn prev(&self) -> PathBuf {
        self.path.with_extension("prev.gfck")
    }

    /// This process's temporary file (`NAME.gfck.HOST-PID.tmp`).
    fn tmp(&self) -> PathBuf {
        self.path
            .with_extension(format!("gfck.{}.tmp", granfluid_io::writer_tag()))
    }

    /// Whether any checkpoint file exists.
    pub fn exists(&self) -> bool {
        self.path.exists() || self.prev().exists()
    }

    /// Write `run` of run `identity` atomically (see the module docs); returns its size in
    /// bytes.
    pub fn write(&self, identity: &RunIdentity, run: &RunCheckpoint) -> Result<u64, CampaignError> {
        let (version, commit) = build();
        let body = rmp_serde::to_vec_named(&BodyRef {
            format: FORMAT,
            version,
            commit,
            identity,
            run,
        })
        .map_err(|e| CampaignError::Json {
            path: self.path.clone(),
            msg: format!("encoding the checkpoint: {e}"),
        })?;
        let tmp = self.tmp();
        let res = (|| -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(MAGIC)?;
            f.write_all(&(body.len() as u64).to_le_bytes())?;
            f.write_all(&crc32fast::hash(&body).to_le_bytes())?;
            f.write_all(&body)?;
            f.sync_all()
        })();
        if let Err(e) = res {
            let _ = std::fs::remove_file(&tmp);
            return Err(CampaignError::Io {
                path: tmp,
                source: e,
            });
        }
        if self.path.exists() {
            std::fs::rename(&self.path, self.prev()).map_err(io_err(&self.path))?;
        }
        std::fs::rename(&tmp, &self.path).map_err(io_err(&tmp))?;
        if let Some(dir) = self.path.parent()
            && let Ok(d) = std::fs::File::open(dir)
        {
            let _ = d.sync_all();
        }
        Ok((HEADER + body.len()) as u64)
    }

    /// The newest usable checkpoint of run `identity`, if any, and a warning for each damaged
    /// file skipped (see the module docs); `Err` for a complete checkpoint of another build or
    /// run.
    pub fn load(
        &self,
        identity: &RunIdentity,
    ) -> Result<(Option<Loaded>, Vec<String>), CampaignError> {
        let mut warnings = Vec::new();
        for path in [self.path.clone(), self.prev()] {
            let bytes = match std::fs::read(&path) {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(CampaignError::Io { path, source: e }),
            };
            match decode(&bytes) {
                Ok(Err(header)) => return Err(refusal(&path, &header)),
                Ok(Ok(body)) => {
                    check(&path, &body, identity)?;
                    let loaded = Loaded {
                        run: body.run,
                        identity: body.identity,
                        path,
                    };
                    return Ok((Some(loaded), warnings));
                }
                Err(why) => warnings.push(format!(
                    "ignoring the damaged checkpoint {}: {why}",
                    path.display()
                )),
            }
        }
        Ok((None, warnings))
    }

    /// Read the identity of the newest usable checkpoint without checking it against a run
    /// (`simulate --resume`, which rebuilds the run from it).
    pub fn read_identity(&self) -> Result<(RunIdentity, Vec<String>), CampaignError> {
        let mut warnings = Vec::new();
        for path in [self.path.clone(), self.prev()] {
            let Ok(bytes) = std::fs::read(&path) else {
                continue;
            };
            match decode(&bytes) {
                Ok(Err(header)) => return Err(refusal(&path, &header)),
                Ok(Ok(b)) => return Ok((b.identity, warnings)),
                Err(why) => warnings.push(format!(
                    "ignoring the damaged checkpoint {}: {why}",
                    path.display()
                )),
            }
        }
        Err(CampaignError::Io {
            path: self.path.clone(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                if warnings.is_empty() {
                    "no checkpoint to resume from".to_string()
                } else {
                    format!(
                        "no usable checkpoint to resume from ({})",
                        warnings.join("; ")
                    )
                },
            ),
        })
    }

    /// Delete the checkpoint files, and temporary ones left by killed processes (after the
    /// run's outputs are complete).
    pub fn remove(&self) -> Result<(), CampaignError> {
        let mut paths = vec![self.path.clone(), self.prev()];
        if let (Some(dir), Some(name)) = (self.path.parent(), self.path.file_name()) {
            let prefix = format!("{}.", name.to_string_lossy());
            if let Ok(entries) = std::fs::read_dir(dir) {
                paths.extend(entries.flatten().map(|e| e.path()).filter(|p| {
                    p.file_name().is_some_and(|n| {
                        let n = n.to_string_lossy();
                        n.starts_with(&prefix) && n.ends_with(".tmp")
                    })
                }));
            }
        }
        for p in paths {
            match std::fs::remove_file(&p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(CampaignError::Io { path: p, source: e }),
            }
        }
        Ok(())
    }
}

/// The payload of a checkpoint file: `Ok(Err(header))` when it is intact but of another build
/// (its header says which), or why the bytes are not a checkpoint.
fn decode(bytes: &[u8]) -> Result<Result<Body, Header>, String> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err("not a granfluid checkpoint (no GFCKPT01 header)".into());
    }
    let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let crc = u32::from_le_bytes(bytes[16..20].try_into().expect("4 bytes"));
    let body = &bytes[HEADER..];
    if body.len() as u64 != len {
        return Err(format!("truncated: {} payload bytes of {len}", body.len()));
    }
    if crc32fast::hash(body) != crc {
        return Err("its checksum does not match (the file is corrupt)".into());
    }
    let header: Header =
        rmp_serde::from_slice(body).map_err(|e| format!("its header does not decode: {e}"))?;
    let (version, commit) = build();
    if header.format != FORMAT || header.version != version || header.commit != commit {
        return Ok(Err(header));
    }
    rmp_serde::from_slice(body)
        .map(Ok)
        .map_err(|e| format!("it does not decode: {e}"))
}

/// The refusal of a checkpoint of another format or build.
fn refusal(path: &Path, b: &Header) -> CampaignError {
    let (version, commit) = build();
    let reason = if b.format != FORMAT {
        format!(
            "it has format {}, this build reads format {FORMAT}",
            b.format
        )
    } else {
        format!(
            "it was written by granfluid {} ({}), this is {version} ({commit}); a run resumes \
             bit-identically only with the build that started it",
            b.version, b.commit
        )
    };
    CampaignError::CheckpointRefused {
        path: path.to_path_buf(),
        reason,
    }
}

/// Refuse a checkpoint of another run (naming what differs).
fn check(path: &Path, b: &Body, identity: &RunIdentity) -> Result<(), CampaignError> {
    if &b.identity != identity {
        let mut diffs = Vec::new();
        let as_json = |x: &RunIdentity| serde_json::to_value(x).unwrap_or_default();
        super::spec::json_diff_labelled(
            "",
            &as_json(&b.identity),
            &as_json(identity),
            ("in the checkpoint", "in this run"),
            &mut diffs,
        );
        return Err(CampaignError::CheckpointRefused {
            path: path.to_path_buf(),
            reason: format!("it belongs to another run: {}", diffs.join("; ")),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity() -> RunIdentity {
        RunIdentity {
            task: crate::campaign::plan::Task {
                eta: 0.2,
                eps: 0.9,
                run: 0,
                seed: 1,
                id: 1,
            },
            params: crate::sim::SimParams::new(100, 0.2, 0.9, 1),
            phases: crate::sim::Phases::new(1.0, 1.0, 1.0),
            observe: None,
            provenance: Vec::new(),
        }
    }

    /// A file with a valid checksum whose header names another build, and whose state has a
    /// shape this build does not know: refused (not skipped as damaged), and kept.
    #[derive(Serialize)]
    struct Foreign {
        format: u32,
        version: String,
        commit: String,
        state_of_another_shape: Vec<u8>,
    }

    #[test]
    fn a_checkpoint_of_another_build_is_refused_not_skipped() {
        let tmp = tempfile::tempdir().unwrap();
        let files = CheckpointFiles::new(tmp.path(), "x");
        for (format, commit) in [(FORMAT, "0000000 exe 00000000"), (FORMAT + 1, "same")] {
            let body = rmp_serde::to_vec_named(&Foreign {
                format,
                version: env!("CARGO_PKG_VERSION").into(),
                commit: commit.into(),
                state_of_another_shape: vec![1, 2, 3],
            })
            .unwrap();
            let mut bytes = MAGIC.to_vec();
            bytes.extend((body.len() as u64).to_le_bytes());
            bytes.extend(crc32fast::hash(&body).to_le_bytes());
            bytes.extend(&body);
            std::fs::write(&files.path, &bytes).unwrap();
            let e = files.load(&identity()).unwrap_err();
            let msg = e.to_string();
            assert!(
                matches!(e, CampaignError::CheckpointRefused { .. })
                    && (msg.contains("written by granfluid") || msg.contains("format")),
                "{msg}"
            );
            assert!(files.read_identity().is_err());
            assert!(files.path.exists(), "kept");
        }
    }
}
