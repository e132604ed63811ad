//! The results folder of a campaign:
//!
//! ```text
//! results/NAME/campaign.json                       normalised campaign (guards the folder)
//! results/NAME/runs/etaE/epsP/runRRRR/*.parquet      per-run tables
//! results/NAME/runs/etaE/epsP/runRRRR/run.json       written last: marks the run complete
//! results/NAME/locks/ID.lock                       advisory locks of runs in progress
//! results/NAME/checkpoints/ID.gfck                 the newest checkpoint of a run in progress
//! results/NAME/ensemble/*.parquet                  reduced ensemble averages
//! results/NAME/tables/*.parquet, tables/*.md        scalar tables
//! ```
//!
//! A run counts as complete only if its `run.json` parses, belongs to this campaign's task and
//! physics settings (N, phase durations, δ, dissipation rule, driving), and every file it lists exists with the
//! recorded size and checksum; anything else in a run folder is debris of an interrupted run and
//! is cleared before the run is redone.

use super::error::{CampaignError, io_err};
use super::plan::Task;
use super::spec::Campaign;
use crate::sim::{Phases, RunSummary};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// One file of a run, as recorded in its `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileRecord {
    /// File name inside the run folder.
    pub name: String,
    /// Size in bytes.
    pub bytes: u64,
    /// FNV-1a 64-bit checksum of the contents, hex.
    pub fnv64: String,
}

impl FileRecord {
    /// The record of the file `name` in `dir`, as it is on disk.
    pub fn of(dir: &Path, name: &str) -> Result<FileRecord, CampaignError> {
        let path = dir.join(name);
        let bytes = fs::read(&path).map_err(io_err(&path))?;
        Ok(FileRecord {
            name: name.to_string(),
            bytes: bytes.len() as u64,
            fnv64: format!("{:016x}", fnv64(&bytes)),
        })
    }
}

/// The `run.json` of a finished run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The task.
    pub task: Task,
    /// The run's scalars.
    pub summary: RunSummary,
    /// Files of the run (all but run.json).
    pub files: Vec<FileRecord>,
    /// The configuration of a run made outside a campaign (`granfluid simulate`); a campaign's
    /// runs take theirs from `campaign.json`, so this is absent there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<RunConfig>,
    /// Wall-clock timings of a run made outside a campaign (they differ between reruns, so
    /// they never enter a Parquet file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timings: Option<RunTimings>,
    /// Where and when the run was made (differs between reruns: never in a Parquet file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<Machine>,
}

/// Where and when a run was made: what changes from one rerun of the same seed to the next and
/// so stays out of the Parquet files (whose bytes must not change), kept in `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// Host name.
    pub host: String,
    /// Processor model (`/proc/cpuinfo`; empty where unknown).
    pub cpu: String,
    /// The pair-prediction kernel that ran (`Scalar`, `Avx2`, `Avx512`).
    pub kernel: String,
    /// Git commit of the build (`granfluid.commit` of the files).
    pub commit: String,
    /// When the run was written, seconds since 1970-01-01 UTC.
    pub finished_unix_s: u64,
}

impl Machine {
    /// This machine, for a run of `n` spheres that asked for kernel `kind`.
    pub fn here(kind: crate::sim::KernelKind, n: usize) -> Machine {
        let host = fs::read_to_string("/proc/sys/kernel/hostname")
            .or_else(|_| fs::read_to_string("/etc/hostname"))
            .map(|s| s.trim().to_string())
            .unwrap_or_default();
        let cpu = fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|m| m.trim().to_string())
            })
            .unwrap_or_default();
        let kernel = crate::sim::kernel::Kernel::select(kind, n)
            .map_or_else(|e| e.to_string(), |k| format!("{k:?}"));
        Machine {
            host,
            cpu,
            kernel,
            commit: crate::provenance::commit(),
            finished_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }
}

/// The full configuration of one run made outside a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Physics and engine parameters.
    pub params: crate::sim::SimParams,
    /// Phase durations.
    pub phases: Phases,
    /// Observation settings (none when nothing was observed).
    pub observe: Option<crate::observe::ObserveConfig>,
    /// Collective sampling plan: (stride in base samples, maximum lag in samples) per shell.
    pub collective_plan: Option<Vec<(u64, usize)>>,
    /// Memory of the correlators [bytes].
    pub observe_memory_bytes: usize,
}

/// Where the wall-clock time of one run went [s].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunTimings {
    /// The whole run: set-up, all phases, observation, tables.
    pub wall_total_s: f64,
    /// Production, including the observers.
    pub production_wall_s: f64,
    /// Production without the observers.
    pub simulation_s: f64,
    /// The observers: sampling (the engine streaming every particle to the sample time, and the
    /// correlators) and the final transforms.
    pub observe_s: f64,
    /// Number of samples taken.
    pub observe_calls: u64,
    /// The observers' final step (FFTs, spectra, tables).
    pub observe_finish_s: f64,
    /// observe_s / simulation_s.
    pub overhead_fraction: f64,
    /// Writing the files.
    pub write_s: f64,
}

/// One table of a run, to be written as `STEM.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFile {
    /// File stem (observable name).
    pub stem: String,
    /// The table.
    pub table: granfluid_io::Table,
    /// Parquet key–value metadata (provenance, conventions, `granfluid.value_columns`).
    pub meta: Vec<(String, String)>,
}

/// Delete the temporary files in `dir` that a process of this host which no longer runs left
/// behind (a kill during a write): `NAME.HOST-PID.K.tmp` of [`granfluid_io::write_atomic`] and
/// `NAME.gfck.HOST-PID.tmp` of the checkpoints. A file whose process still runs is in use, and
/// one written on another host (nodes sharing the folder) cannot be judged here: both stay.
fn clear_stale_tmp(dir: &Path) {
    let here = granfluid_io::writer_tag();
    let host = here.rsplit_once('-').map_or("", |h| h.0).to_string();
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let parts: Vec<&str> = name.split('.').collect();
        if parts.len() < 4 || parts[parts.len() - 1] != "tmp" {
            continue;
        }
        let tag = if parts[parts.len() - 3] == "gfck" {
            parts[parts.len() - 2]
        } else {
            parts[parts.len() - 3]
        };
        let Some((h, pid)) = tag.rsplit_once('-') else {
            continue;
        };
        if h == host
            && let Ok(pid) = pid.parse::<i32>()
            && !process_alive(pid)
        {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Whether process `pid` exists (signal 0 probes without sending anything).
fn process_alive(pid: i32) -> bool {
    #[cfg(unix)]
    {
        // SAFETY: kill with signal 0 sends nothing; it only reports whether the process exists.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// FNV-1a, 64 bit.
pub fn fnv64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Paths of one campaign's results folder.
#[derive(Debug, Clone)]
pub struct Store {
    /// `results/NAME`.
    pub root: PathBuf,
    /// The campaign's physics settings a complete run must have been made with.
    expect: Expect,
    campaign: Campaign,
}

/// What a run's summary must agree with to count as a run of this campaign.
#[derive(Debug, Clone, PartialEq)]
struct Expect {
    n: usize,
    delta: f64,
    dissipation: crate::sim::Dissipation,
    drive: bool,
}

impl Expect {
    fn matches(&self, s: &RunSummary, phases: &Phases) -> bool {
        s.n == self.n
            && s.t_eq == phases.t_eq
            && s.t_relax == phases.t_relax
            && s.t_run == phases.t_run
            && s.delta == self.delta
            && s.dissipation == self.dissipation
            && s.drive == self.drive
    }
}

impl Store {
    /// The folder of campaign `c` under `results`.
    pub fn new(results: &Path, c: &Campaign) -> Store {
        Store {
            root: results.join(&c.name),
            expect: Expect {
                n: c.n,
                delta: c.engine.delta,
                dissipation: c.engine.dissipation,
                drive: c.driving.drive,
            },
            campaign: c.clone(),
        }
    }

    /// Folder of one run.
    pub fn run_dir(&self, t: &Task) -> PathBuf {
        self.root.join("runs").join(t.rel_dir())
    }

    /// Lock file of one run.
    pub fn lock_path(&self, t: &Task) -> PathBuf {
        self.root.join("locks").join(format!("{:016x}.lock", t.id))
    }

    /// The checkpoint files of task `t` (`checkpoints/ID.gfck`).
    pub fn checkpoint_files(&self, t: &Task) -> super::checkpoint::CheckpointFiles {
        super::checkpoint::CheckpointFiles::new(
            &self.root.join("checkpoints"),
            &format!("{:016x}", t.id),
        )
    }

    /// The ensemble folder.
    pub fn ensemble_dir(&self) -> PathBuf {
        self.root.join("ensemble")
    }

    /// The tables folder.
    pub fn tables_dir(&self) -> PathBuf {
        self.root.join("tables")
    }

    fn campaign_json(&self) -> PathBuf {
        self.root.join("campaign.json")
    }

    /// Rename run folders of the hive-style layout of granfluid ≤ 0.1 (`eta=0.1/eps=0.9/run=0003`)
    /// to today's (`eta0.1/eps0.9/run0003`, [`crate::campaign::plan::point_dir`]), so that a
    /// results folder made before the change resumes instead of being redone. Each rename is
    /// atomic; an interrupted migration continues at the next call, and a folder another process
    /// has just renamed is skipped. Returns the number of folders renamed.
    pub fn migrate_layout(&self) -> Result<usize, CampaignError> {
        fn level(dir: &Path, depth: usize) -> Result<usize, CampaignError> {
            let Ok(entries) = fs::read_dir(dir) else {
                return Ok(0);
            };
            let mut renamed = 0;
            let mut names: Vec<String> = entries
                .filter_map(|e| e.ok())
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            let prefix = ["eta=", "eps=", "run="][depth];
            for name in names {
                let mut path = dir.join(&name);
                if let Some(value) = name.strip_prefix(prefix) {
                    let new = dir.join(format!("{}{value}", &prefix[..3]));
                    if new.exists() {
                        return Err(CampaignError::Mismatch {
                            path: path.clone(),
                            why: format!(
                                "both {} and {} exist (old and new layout); keep one",
                                path.display(),
                                new.display()
                            ),
                        });
                    }
                    match fs::rename(&path, &new) {
                        Ok(()) => renamed += 1,
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                        Err(e) => return Err(io_err(&path)(e)),
                    }
                    path = new;
                }
                if depth < 2 {
                    renamed += level(&path, depth + 1)?;
                }
            }
            Ok(renamed)
        }
        level(&self.root.join("runs"), 0)
    }

    /// Create the folder for `c`, or check that the existing folder holds the same campaign or
    /// one that `c` only extends (then record the extension).
    pub fn prepare(&self, c: &Campaign) -> Result<(), CampaignError> {
        for d in [
            self.root.join("runs"),
            self.root.join("locks"),
            self.root.join("checkpoints"),
        ] {
            fs::create_dir_all(&d).map_err(io_err(&d))?;
        }
        for d in ["", "checkpoints", "ensemble", "tables"] {
            clear_stale_tmp(&self.root.join(d));
        }
        self.migrate_layout()?;
        let path = self.campaign_json();
        if path.exists() {
            let old = self.stored_campaign()?;
            if &old != c {
                c.extends(&old).map_err(|why| CampaignError::Mismatch {
                    path: self.root.clone(),
                    why,
                })?;
            } else {
                return Ok(());
            }
        }
        let json = serde_json::to_string_pretty(c).expect("campaign serialises");
        granfluid_io::write_atomic(&path, json.as_bytes())?;
        Ok(())
    }

    /// The campaign recorded in the folder.
    pub fn stored_campaign(&self) -> Result<Campaign, CampaignError> {
        let path = self.campaign_json();
        let s = fs::read_to_string(&path).map_err(io_err(&path))?;
        serde_json::from_str(&s).map_err(|e| CampaignError::Json {
            path,
            msg: e.to_string(),
        })
    }

    /// The record of a complete run, or `None` if the run is missing, unfinished or damaged.
    pub fn complete_record(&self, t: &Task) -> Option<RunRecord> {
        let dir = self.run_dir(t);
        let s = fs::read_to_string(dir.join("run.json")).ok()?;
        let rec: RunRecord = serde_json::from_str(&s).ok()?;
        // The task (seed, η, ε, run) and the physics settings must be this campaign's: a run
        // made under other settings (e.g. after campaign.json was replaced by hand) is redone.
        if rec.task != *t
            || !self
                .expect
                .matches(&rec.summary, &self.campaign.phases_at(t.eta, t.eps))
        {
            return None;
        }
        for f in &rec.files {
            let bytes = fs::read(dir.join(&f.name)).ok()?;
            if bytes.len() as u64 != f.bytes || format!("{:016x}", fnv64(&bytes)) != f.fnv64 {
                return None;
            }
        }
        Some(rec)
    }

    /// Remove whatever an interrupted run left behind and create its empty folder.
    pub fn clear_run(&self, t: &Task) -> Result<PathBuf, CampaignError> {
        let dir = self.run_dir(t);
        if dir.exists() {
            fs::remove_dir_all(&dir).map_err(io_err(&dir))?;
        }
        fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        Ok(dir)
    }

    /// Write the tables of a finished run, then its `run.json` (last, atomically).
    pub fn write_run(
        &self,
        t: &Task,
        summary: &RunSummary,
        tables: &[RunFile],
    ) -> Result<(), CampaignError> {
        let dir = self.clear_run(t)?;
        let rec = RunRecord {
            task: *t,
            summary: summary.clone(),
            files: Vec::new(),
            config: None,
            timings: None,
            machine: Some(Machine::here(crate::sim::KernelKind::Auto, summary.n)),
        };
        write_run_folder(&dir, rec, tables).map(|_| ())
    }
}

/// Write the tables of a finished run into `dir`, then its `run.json` (last, atomically), with
/// the files' sizes and checksums added to `rec` (after any the caller has already written and
/// listed, such as the configurations of `--dump-every`, [`FileRecord::of`]): the one format of
/// a run folder, for campaign runs and `granfluid simulate --out` alike. A record that carries timings gets the time spent
/// writing the tables as `write_s`. Returns the record as written.
pub fn write_run_folder(
    dir: &Path,
    mut rec: RunRecord,
    tables: &[RunFile],
) -> Result<RunRecord, CampaignError> {
    let t0 = std::time::Instant::now();
    for f in tables {
        let fname = format!("{}.parquet", f.stem);
        let path = dir.join(&fname);
        crate::provenance::write_table(&path, &f.stem, &f.table, &f.meta)?;
        rec.files.push(FileRecord::of(dir, &fname)?);
    }
    if let Some(t) = rec.timings.as_mut() {
        t.write_s = t0.elapsed().as_secs_f64();
    }
    let json = serde_json::to_string_pretty(&rec).expect("record serialises");
    // A record that cannot be read back would make the run look unfinished forever.
    if let Err(e) = serde_json::from_str::<RunRecord>(&json) {
        return Err(CampaignError::Json {
            path: dir.join("run.json"),
            msg: format!("record does not read back: {e}"),
        });
    }
    granfluid_io::write_atomic(&dir.join("run.json"), json.as_bytes())?;
    Ok(rec)
}
