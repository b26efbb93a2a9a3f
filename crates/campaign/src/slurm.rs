//! Slurm: an sbatch job array with one task per shard of a sweep, and a merge job
//! that runs when every task succeeded (`--dependency=afterok`).
//!
//! Task `K` of `N` runs `wallfollow sweep SPEC --shard K/N --out DIR/shard-K`; the merge
//! job runs `wallfollow merge DIR/shard-0 ... --out DIR`, so DIR/results.csv ends up as
//! a local run of the sweep writes it. A task whose sweep exits 1 (some runs failed,
//! and are recorded) counts as done; any other failure (bad input, a crash, a time
//! limit) fails it and the merge never starts; submitting the same array again
//! resumes each shard where it stopped.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::journal::write_atomic;
use super::spec::Spec;
use super::{SweepError, io_err};

/// What to write.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// Array tasks (= shards), >= 1.
    pub array_size: usize,
    /// CPUs per task (`--cpus-per-task`); each task runs that many runs at a time.
    pub cpus_per_task: usize,
    /// More `#SBATCH` options for both jobs, e.g. `--partition=short`, `--time=01:00:00`.
    pub sbatch_args: Vec<String>,
    /// The `wallfollow` binary the jobs run (absolute).
    pub exe: PathBuf,
}

/// The scripts written.
#[derive(Debug, Clone)]
pub struct SlurmScripts {
    /// DIR/slurm/sweep.sbatch: the job array.
    pub array: PathBuf,
    /// DIR/slurm/merge.sbatch: the merge job.
    pub merge: PathBuf,
    /// Shards (array tasks).
    pub shards: usize,
    /// The output directory (absolute).
    pub out: PathBuf,
}

/// Quotes `s` for a POSIX shell.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map_or_else(|_| p.to_path_buf(), |d| d.join(p))
    }
}

/// The job array's script.
pub fn array_script(spec: &Path, out: &Path, opts: &SlurmOptions) -> String {
    let n = opts.array_size.max(1);
    let out_s = out.display().to_string();
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str("# Written by `wallfollow sweep --slurm`: one array task per shard of the sweep.\n");
    s.push_str("#SBATCH --job-name=wallfollow-sweep\n");
    s.push_str(&format!("#SBATCH --array=0-{}\n", n - 1));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", opts.cpus_per_task.max(1)));
    s.push_str(&format!("#SBATCH --output={out_s}/slurm/shard-%a.log\n"));
    for a in &opts.sbatch_args {
        s.push_str(&format!("#SBATCH {a}\n"));
    }
    s.push_str("set -u\n");
    s.push_str("K=\"$SLURM_ARRAY_TASK_ID\"\n");
    s.push_str(&format!(
        "{} sweep {} --shard \"$K/{n}\" --out {}\"/shard-$K\" --jobs \"${{SLURM_CPUS_PER_TASK:-{}}}\"\n",
        sh(&opts.exe.display().to_string()),
        sh(&spec.display().to_string()),
        sh(&out_s),
        opts.cpus_per_task.max(1)
    ));
    s.push_str("rc=$?\n");
    s.push_str("# 1: some runs failed; they are recorded, and `wallfollow merge` reports them\n");
    s.push_str("if [ \"$rc\" -eq 1 ]; then exit 0; fi\n");
    s.push_str("exit \"$rc\"\n");
    s
}

/// The merge job's script.
pub fn merge_script(out: &Path, opts: &SlurmOptions) -> String {
    let n = opts.array_size.max(1);
    let out_s = out.display().to_string();
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str("# Written by `wallfollow sweep --slurm`: joins the shards once every array task is done.\n");
    s.push_str("#SBATCH --job-name=wallfollow-merge\n");
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str("#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!("#SBATCH --output={out_s}/slurm/merge.log\n"));
    for a in &opts.sbatch_args {
        s.push_str(&format!("#SBATCH {a}\n"));
    }
    s.push_str("set -u\n");
    s.push_str(&format!("exec {} merge \\\n", sh(&opts.exe.display().to_string())));
    for k in 0..n {
        s.push_str(&format!("  {} \\\n", sh(&format!("{out_s}/shard-{k}"))));
    }
    s.push_str(&format!("  --out {}\n", sh(&out_s)));
    s
}

/// Validates the sweep (bad input is found here, not on the cluster) and writes
/// DIR/slurm/sweep.sbatch and DIR/slurm/merge.sbatch.
///
/// # Errors
/// Input errors of the spec ([`Spec::validate`]); I/O.
pub fn write_scripts(spec: &Spec, out: &Path, opts: &SlurmOptions) -> Result<SlurmScripts, SweepError> {
    spec.validate()?;
    let out = absolute(out);
    let dir = out.join("slurm");
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let spec_path = spec.path.canonicalize().unwrap_or_else(|_| absolute(&spec.path));
    let array = dir.join("sweep.sbatch");
    let merge = dir.join("merge.sbatch");
    write_atomic(&array, array_script(&spec_path, &out, opts).as_bytes())?;
    write_atomic(&merge, merge_script(&out, opts).as_bytes())?;
    Ok(SlurmScripts { array, merge, shards: opts.array_size.max(1), out })
}

/// Runs `sbatch --parsable ARGS...` and returns the job id.
fn sbatch(args: &[&str]) -> Result<String, SweepError> {
    let o = Command::new("sbatch").arg("--parsable").args(args).output().map_err(|e| {
        SweepError::Other(format!(
            "cannot run sbatch ({e}): is this a Slurm login node? the scripts are written"
        ))
    })?;
    let stdout = String::from_utf8_lossy(&o.stdout);
    if !o.status.success() {
        let stderr = String::from_utf8_lossy(&o.stderr);
        return Err(SweepError::Other(format!("sbatch {} failed: {}", args.join(" "), stderr.trim())));
    }
    // --parsable prints "jobid" or "jobid;cluster"
    let id = stdout.trim().split(';').next().unwrap_or("").trim().to_owned();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(SweepError::Other(format!("sbatch printed no job id: {stdout:?}")));
    }
    Ok(id)
}

/// Submits the array, then the merge job depending on it (`afterok`). Returns
/// (array job id, merge job id).
///
/// # Errors
/// [`SweepError::Other`] if sbatch is missing or refuses a job.
pub fn submit(scripts: &SlurmScripts) -> Result<(String, String), SweepError> {
    let array = sbatch(&[&scripts.array.display().to_string()])?;
    let dependency = format!("--dependency=afterok:{array}");
    let merge = sbatch(&[&dependency, &scripts.merge.display().to_string()])?;
    Ok((array, merge))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_run_shards_then_merge() {
        let opts = SlurmOptions {
            array_size: 3,
            cpus_per_task: 2,
            sbatch_args: vec!["--time=00:10:00".into()],
            exe: "/opt/bin/wall follow".into(),
        };
        let a = array_script(Path::new("/s/it's.toml"), Path::new("/o"), &opts);
        assert!(a.contains("#SBATCH --array=0-2\n"));
        assert!(a.contains("#SBATCH --cpus-per-task=2\n"));
        assert!(a.contains("#SBATCH --time=00:10:00\n"));
        assert!(a.contains(
            "'/opt/bin/wall follow' sweep '/s/it'\\''s.toml' --shard \"$K/3\" --out '/o'\"/shard-$K\" --jobs \"${SLURM_CPUS_PER_TASK:-2}\"\n"
        ));
        let m = merge_script(Path::new("/o"), &opts);
        assert!(
            m.contains("merge \\\n  '/o/shard-0' \\\n  '/o/shard-1' \\\n  '/o/shard-2' \\\n  --out '/o'\n"),
            "{m}"
        );
    }
}
