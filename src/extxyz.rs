//! Configurations in and out as extended XYZ, the format OVITO, ASE (and through it freud and
//! dynasor) read: one frame per block,
//!
//! ```text
//! 500
//! Lattice="8.06 0 0 0 8.06 0 0 0 8.06" Properties=species:S:1:pos:R:3:unwrapped:R:3:vel:R:3 Time=2 pbc="T T T" …
//! X 0.1 0.2 0.3 0.1 0.2 8.36 0.5 -1.2 0.3
//! ```
//!
//! `pos` are the positions folded into [0, L)³, `unwrapped` the continuous ones (r + L·image, for
//! displacements), `vel` the velocities; `Time` is the time since the start of production. Units
//! are those of every granfluid output (a, τ = a√(m/k_B T); the comment line says so): ASE
//! calls them Å and its own time unit, and a user converts as needed. Numbers are written in the
//! shortest form that reads back to the same `f64`, so a frame read back (here or by ASE) gives
//! bit-identical positions.
//!
//! [`Dump`] writes frames at fixed times of production (`simulate --dump-every DT`);
//! [`read_frames`] reads them back (`simulate --from FILE`).

use crate::sim::{Observer, Snapshot, StartState};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors of reading a configuration.
#[derive(Debug, Error)]
pub enum ExtxyzError {
    /// File-system error.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The text is not extended XYZ as granfluid reads it.
    #[error("{path}:{line}: {msg}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Line number (1-based).
        line: usize,
        /// What is wrong.
        msg: String,
    },
}

/// One configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Side L of the cubic periodic box [a].
    pub box_l: f64,
    /// `Time` of the comment line (NaN if absent) [τ].
    pub time: f64,
    /// Positions [a] (`pos`).
    pub pos: Vec<[f64; 3]>,
    /// Unwrapped positions [a] (`unwrapped`), if present.
    pub unwrapped: Option<Vec<[f64; 3]>>,
    /// Velocities [a/τ] (`vel`, `velo` or `velocities`), if present.
    pub vel: Option<Vec<[f64; 3]>>,
}

impl Frame {
    /// The start state of a run: positions, velocities, and the image counters that the
    /// unwrapped positions imply (so that displacements continue across the restart).
    pub fn start_state(&self) -> StartState {
        let images = self.unwrapped.as_ref().map(|u| {
            u.iter()
                .zip(&self.pos)
                .map(|(u, r)| std::array::from_fn(|k| ((u[k] - r[k]) / self.box_l).round() as i32))
                .collect()
        });
        StartState {
            pos: self.pos.clone(),
            vel: self.vel.clone(),
            images,
        }
    }
}

/// Write one frame of `snap` with the extra comment-line entries `info` (key, value).
pub fn write_frame(
    w: &mut impl Write,
    snap: &Snapshot<'_>,
    info: &[(String, String)],
) -> std::io::Result<()> {
    let l = snap.box_l;
    writeln!(w, "{}", snap.pos.len())?;
    write!(
        w,
        "Lattice=\"{l} 0 0 0 {l} 0 0 0 {l}\" Properties=species:S:1:pos:R:3:unwrapped:R:3:vel:R:3 Time={} pbc=\"T T T\" units=\"length a, time tau = a sqrt(m/kT)\"",
        snap.t
    )?;
    for (k, v) in info {
        write!(w, " {k}={v}")?;
    }
    writeln!(w)?;
    for i in 0..snap.pos.len() {
        let (r, u, v) = (snap.pos[i], snap.unwrapped[i], snap.vel[i]);
        writeln!(
            w,
            "X {} {} {} {} {} {} {} {} {}",
            r[0], r[1], r[2], u[0], u[1], u[2], v[0], v[1], v[2]
        )?;
    }
    Ok(())
}

/// The value of `key=value` or `key="value"` in a comment line.
fn comment_value(line: &str, key: &str) -> Option<String> {
    let mut rest = line;
    while let Some(i) = rest.find('=') {
        let k = rest[..i].rsplit(char::is_whitespace).next().unwrap_or("");
        let after = &rest[i + 1..];
        let (v, next) = if let Some(q) = after.strip_prefix('"') {
            let end = q.find('"')?;
            (&q[..end], &q[end + 1..])
        } else {
            let end = after.find(char::is_whitespace).unwrap_or(after.len());
            (&after[..end], &after[end..])
        };
        if k.eq_ignore_ascii_case(key) {
            return Some(v.to_string());
        }
        rest = next;
    }
    None
}

/// Read every frame of an extended-XYZ text. Needs a cubic, diagonal `Lattice` and a `pos`
/// property; reads `unwrapped` and `vel` (also `velo`, `velocities`) when present.
pub fn parse_frames(text: &str, path: &Path) -> Result<Vec<Frame>, ExtxyzError> {
    let err = |line: usize, msg: String| ExtxyzError::Format {
        path: path.to_path_buf(),
        line,
        msg,
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        if lines[k].trim().is_empty() {
            k += 1;
            continue;
        }
        let n: usize = lines[k].trim().parse().map_err(|_| {
            err(
                k + 1,
                format!("expected the number of particles, found {:?}", lines[k]),
            )
        })?;
        let comment = *lines
            .get(k + 1)
            .ok_or_else(|| err(k + 2, "missing comment line".into()))?;
        let lattice = comment_value(comment, "Lattice").ok_or_else(|| {
            err(
                k + 2,
                "no Lattice=\"…\" (a periodic cubic box is needed)".into(),
            )
        })?;
        let m: Vec<f64> = lattice
            .split_whitespace()
            .map(|x| x.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| err(k + 2, format!("Lattice=\"{lattice}\" is not 9 numbers")))?;
        let cubic = m.len() == 9
            && [1, 2, 3, 5, 6, 7].iter().all(|&j| m[j] == 0.0)
            && m[0] == m[4]
            && m[0] == m[8]
            && m[0] > 0.0;
        if !cubic {
            return Err(err(
                k + 2,
                format!("Lattice=\"{lattice}\": only a cubic box L 0 0 0 L 0 0 0 L is supported"),
            ));
        }
        let props = comment_value(comment, "Properties")
            .unwrap_or_else(|| "species:S:1:pos:R:3".to_string());
        let p: Vec<&str> = props.split(':').collect();
        if !p.len().is_multiple_of(3) {
            return Err(err(
                k + 2,
                format!("Properties={props} is not name:type:count triples"),
            ));
        }
        // Column ranges of each property.
        let (mut col, mut pos, mut unw, mut vel) = (0usize, None, None, None);
        for t in p.chunks(3) {
            let count: usize = t[2]
                .parse()
                .map_err(|_| err(k + 2, format!("Properties={props}: count {:?}", t[2])))?;
            match (t[0], t[1], count) {
                ("pos", "R", 3) => pos = Some(col),
                ("unwrapped", "R", 3) => unw = Some(col),
                ("vel" | "velo" | "velocities", "R", 3) => vel = Some(col),
                _ => {}
            }
            col += count;
        }
        let pos_col =
            pos.ok_or_else(|| err(k + 2, format!("Properties={props} has no pos:R:3")))?;
        let time = comment_value(comment, "Time")
            .and_then(|t| t.parse().ok())
            .unwrap_or(f64::NAN);
        let mut f = Frame {
            box_l: m[0],
            time,
            pos: Vec::with_capacity(n),
            unwrapped: unw.map(|_| Vec::with_capacity(n)),
            vel: vel.map(|_| Vec::with_capacity(n)),
        };
        for i in 0..n {
            let ln = k + 2 + i;
            let line = lines
                .get(ln)
                .ok_or_else(|| err(ln + 1, format!("frame ends after {i} of {n} particles")))?;
            let w: Vec<&str> = line.split_whitespace().collect();
            if w.len() < col {
                return Err(err(
                    ln + 1,
                    format!("{} columns, Properties need {col}", w.len()),
                ));
            }
            let v3 = |c: usize| -> Result<[f64; 3], ExtxyzError> {
                let mut out = [0.0; 3];
                for (j, o) in out.iter_mut().enumerate() {
                    *o = w[c + j]
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            err(ln + 1, format!("{:?} is not a finite number", w[c + j]))
                        })?;
                }
                Ok(out)
            };
            f.pos.push(v3(pos_col)?);
            if let (Some(c), Some(u)) = (unw, f.unwrapped.as_mut()) {
                u.push(v3(c)?);
            }
            if let (Some(c), Some(v)) = (vel, f.vel.as_mut()) {
                v.push(v3(c)?);
            }
        }
        frames.push(f);
        k += 2 + n;
    }
    if frames.is_empty() {
        return Err(err(1, "no frame".into()));
    }
    Ok(frames)
}

/// Read every frame of the extended-XYZ file `path`.
pub fn read_frames(path: &Path) -> Result<Vec<Frame>, ExtxyzError> {
    let text = std::fs::read_to_string(path).map_err(|e| ExtxyzError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    parse_frames(&text, path)
}

/// Writes a frame every `every` time units of production (t = 0, every, 2·every, …) into a
/// temporary file beside `path`; [`Dump::finish`] renames it to `path` once the run has ended,
/// so a run that fails or is interrupted leaves no half-written trajectory (the temporary file
/// is removed when the dump is dropped unfinished).
#[derive(Debug)]
pub struct Dump {
    every: f64,
    t_end: f64,
    frames: u64,
    info: Vec<(String, String)>,
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
    error: Option<std::io::Error>,
}

impl Dump {
    /// A dump of production (duration `t_run`) into `path`, every `every`, with the extra
    /// comment-line entries `info`.
    pub fn create(
        path: &Path,
        every: f64,
        t_run: f64,
        info: Vec<(String, String)>,
    ) -> std::io::Result<Dump> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(format!(".{}.tmp", std::process::id()));
        let tmp = PathBuf::from(tmp);
        let out = BufWriter::new(File::create(&tmp)?);
        Ok(Dump {
            every,
            t_end: t_run,
            frames: 0,
            info,
            path: path.to_path_buf(),
            tmp,
            out: Some(out),
            error: None,
        })
    }

    /// The final name of the trajectory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Flush, sync and rename the file to its final name; returns the number of frames.
    pub fn finish(mut self) -> std::io::Result<u64> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let out = self.out.take().expect("finish is called once");
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&self.tmp, &self.path)?;
        Ok(self.frames)
    }
}

impl Drop for Dump {
    fn drop(&mut self) {
        if self.out.is_some() {
            self.out = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

impl Observer for Dump {
    fn next_sample_time(&self) -> Option<f64> {
        let t = self.frames as f64 * self.every;
        (t <= self.t_end * (1.0 + 1e-12) && self.error.is_none()).then_some(t)
    }

    fn observe(&mut self, snap: &Snapshot<'_>) {
        if let Some(w) = self.out.as_mut()
            && let Err(e) = write_frame(w, snap, &self.info)
        {
            self.error = Some(e);
        }
        self.frames += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_frame_reads_back_bit_for_bit() {
        let pos = vec![[0.1, 2.0 / 3.0, 7.999_999_999], [1e-300, 4.0, 5.5]];
        let unwrapped = vec![[8.1, 2.0 / 3.0, -0.000_000_001], [1e-300, -4.0, 5.5]];
        let vel = vec![[-1.25, 0.3, 1.0 / 7.0], [0.0, -0.0, 2.5e-8]];
        let snap = Snapshot {
            t: 2.5,
            box_l: 8.0,
            pos: &pos,
            unwrapped: &unwrapped,
            vel: &vel,
            build_s: 0.0,
        };
        let mut buf = Vec::new();
        write_frame(&mut buf, &snap, &[("eta".into(), "0.2".into())]).unwrap();
        write_frame(&mut buf, &snap, &[]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let frames = parse_frames(&text, Path::new("t.extxyz")).unwrap();
        assert_eq!(frames.len(), 2);
        let f = &frames[0];
        assert_eq!((f.box_l, f.time), (8.0, 2.5));
        assert_eq!(f.pos, pos);
        assert_eq!(f.unwrapped.as_ref().unwrap(), &unwrapped);
        assert_eq!(f.vel.as_ref().unwrap(), &vel);
        assert_eq!(
            f.start_state().images.unwrap(),
            vec![[1, 0, -1], [0, -1, 0]]
        );
    }

    #[test]
    fn bad_frames_name_the_line() {
        let p = Path::new("bad.extxyz");
        let e = parse_frames(
            "2\nLattice=\"4 0 0 0 4 0 0 0 4\" Properties=species:S:1:pos:R:3\nX 0 0 0\n",
            p,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "bad.extxyz:4: frame ends after 1 of 2 particles");
        let e = parse_frames("1\nLattice=\"4 0 0 0 5 0 0 0 4\"\nX 0 0 0\n", p)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("bad.extxyz:2: Lattice=\"4 0 0 0 5 0 0 0 4\": only a cubic box"),
            "{e}"
        );
        let e = parse_frames("1\nLattice=\"4 0 0 0 4 0 0 0 4\"\nX 0 nan 0\n", p)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "bad.extxyz:3: \"nan\" is not a finite number");
    }
}
