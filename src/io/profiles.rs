//! Radial fields of a run: `profiles.csv` (long format: one row per time,
//! bubble and cell) and, for ParaView, `profiles/profile_NNNN.vtu` collected
//! in `profiles.pvd`. Written by [`ProfileWriter`], an [`Observer`] that acts
//! on [`Observer::profiles`] (and keeps the [`Observer::run_constants`], which
//! every `.vtu` carries as field data).

use super::output::format_f64;
use super::vtu::{profiles_grid, write_pvd};
use crate::model::{Observer, Profile};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the CSV file of profiles.
pub const PROFILES_CSV: &str = "profiles.csv";
/// Name of the ParaView collection.
pub const PROFILES_PVD: &str = "profiles.pvd";
/// Sub-directory of the `.vtu` files.
pub const PROFILES_DIR: &str = "profiles";

/// Writes every snapshot of the radial fields as it arrives.
pub struct ProfileWriter {
    dir: PathBuf,
    csv: Option<std::io::BufWriter<std::fs::File>>,
    entries: Vec<(f64, String)>,
    constants: Vec<(String, Vec<f64>)>,
}

impl ProfileWriter {
    /// Write into `dir` (created on the first snapshot).
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            csv: None,
            entries: vec![],
            constants: vec![],
        }
    }

    /// Files written so far, relative to the output directory.
    pub fn files(&self) -> Vec<String> {
        if self.entries.is_empty() {
            vec![]
        } else {
            vec![PROFILES_CSV.into(), PROFILES_PVD.into(), format!("{PROFILES_DIR}/")]
        }
    }
}

impl Observer for ProfileWriter {
    fn start(&mut self, _columns: &[String]) -> std::io::Result<()> {
        Ok(())
    }

    fn sample(&mut self, _t: f64, _values: &[f64]) -> std::io::Result<()> {
        Ok(())
    }

    fn run_constants(&mut self, constants: &[(String, f64)]) -> std::io::Result<()> {
        self.constants = constants.iter().map(|(k, v)| (k.clone(), vec![*v])).collect();
        Ok(())
    }

    fn profiles(&mut self, t: f64, profiles: &[Profile]) -> std::io::Result<()> {
        if profiles.is_empty() {
            return Ok(());
        }
        if self.csv.is_none() {
            std::fs::create_dir_all(self.dir.join(PROFILES_DIR))?;
            let mut w = std::io::BufWriter::new(std::fs::File::create(self.dir.join(PROFILES_CSV))?);
            let names: Vec<&str> = profiles[0].fields.iter().map(|f| f.0.as_str()).collect();
            writeln!(w, "t,bubble,cell,x,r,{}", names.join(","))?;
            self.csv = Some(w);
        }
        let w = self.csv.as_mut().expect("opened above");
        for p in profiles {
            for j in 0..p.r.len() {
                write!(
                    w,
                    "{},{},{},{},{}",
                    format_f64(t),
                    p.bubble,
                    j,
                    format_f64(p.x[j]),
                    format_f64(p.r[j])
                )?;
                for (_, v) in &p.fields {
                    write!(w, ",{}", format_f64(v[j]))?;
                }
                writeln!(w)?;
            }
        }
        w.flush()?;
        let file = format!("{PROFILES_DIR}/profile_{:04}.vtu", self.entries.len());
        let mut grid = profiles_grid(profiles);
        grid.field_data.extend(self.constants.iter().cloned());
        grid.write(&self.dir.join(&file))?;
        self.entries.push((t, file));
        write_pvd(&self.dir.join(PROFILES_PVD), &self.entries)
    }
}

/// Read `profiles.csv` back: the snapshots in time order, each with its bubbles' profiles.
pub fn read_profiles_csv(path: &Path) -> Result<Vec<(f64, Vec<Profile>)>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("reading `{}`: {e}", path.display()))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| e.to_string())?
        .iter()
        .map(String::from)
        .collect();
    if header.len() < 5 || header[..5] != ["t", "bubble", "cell", "x", "r"] {
        return Err(format!(
            "`{}` is not a profiles table (header {header:?})",
            path.display()
        ));
    }
    let names = &header[5..];
    let mut out: Vec<(f64, Vec<Profile>)> = vec![];
    for (line, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| format!("`{}` line {}: {e}", path.display(), line + 2))?;
        let num = |i: usize| -> Result<f64, String> {
            let v = rec.get(i).unwrap_or("");
            v.parse::<f64>()
                .map_err(|_| format!("`{}` line {}: `{v}` is not a number", path.display(), line + 2))
        };
        let (t, bubble) = (num(0)?, num(1)? as usize);
        if out.last().is_none_or(|s| s.0 != t) {
            out.push((t, vec![]));
        }
        let snap = &mut out.last_mut().expect("pushed above").1;
        if snap.last().is_none_or(|p| p.bubble != bubble) {
            snap.push(Profile {
                bubble,
                x: vec![],
                r: vec![],
                fields: names.iter().map(|n| (n.clone(), vec![])).collect(),
            });
        }
        let p = snap.last_mut().expect("pushed above");
        p.x.push(num(3)?);
        p.r.push(num(4)?);
        for (k, f) in p.fields.iter_mut().enumerate() {
            f.1.push(num(5 + k)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshots_are_written_as_they_come() {
        let dir = std::env::temp_dir().join(format!("foamgrowth-profiles-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut w = ProfileWriter::new(&dir);
        let p = Profile {
            bubble: 1,
            x: vec![0.1, 0.5],
            r: vec![1.0, 1.2],
            fields: vec![("A_rr".into(), vec![0.5, 0.9])],
        };
        w.profiles(0.0, std::slice::from_ref(&p)).unwrap();
        w.profiles(2.5, &[p]).unwrap();
        let csv = std::fs::read_to_string(dir.join(PROFILES_CSV)).unwrap();
        assert_eq!(csv.lines().count(), 5);
        assert!(csv.starts_with("t,bubble,cell,x,r,A_rr\n0,1,0,0.1,1,0.5\n"));
        let pvd = std::fs::read_to_string(dir.join(PROFILES_PVD)).unwrap();
        assert!(pvd.contains("profiles/profile_0001.vtu") && pvd.contains("timestep=\"2.5e0\""));
        assert!(dir.join("profiles/profile_0000.vtu").exists());
        let back = read_profiles_csv(&dir.join(PROFILES_CSV)).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1].0, 2.5);
        assert_eq!(back[1].1[0].fields[0].1, vec![0.5, 0.9]);
        assert_eq!(back[0].1[0].r, vec![1.0, 1.2]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
