//! Joining the output directories of a sweep's shards into one.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::journal::{self, JOURNAL, Manifest, Record, Status};
use super::lock::DirLock;
use super::{SweepError, io_err};

/// What a merge did.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// Runs in the merged results (all the sweep's runs).
    pub runs: usize,
    /// Of which failed.
    pub failed: usize,
    /// The merged results file.
    pub results: PathBuf,
}

/// Ids shown in a message, at most a few.
fn some_ids<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    let ids: Vec<&str> = ids.collect();
    let mut s = ids.iter().take(8).copied().collect::<Vec<_>>().join(", ");
    if ids.len() > 8 {
        let _ = write!(s, ", ... ({} more)", ids.len() - 8);
    }
    s
}

/// Merges the sweep output directories `inputs` (shards of one sweep, written by
/// `sweep --shard K/N`) into `out`: its journal, results.csv and timing.csv are those
/// that one unsharded run of the sweep writes, byte for byte in results.csv.
///
/// # Errors
/// [`SweepError::Merge`] (an input error) if an input is not a sweep directory,
/// holds another sweep than the first, or if a run is missing from all inputs or
/// present in two; [`SweepError::OutDir`] if `out` holds another sweep, is one of
/// the inputs or is locked by a sweep or merge writing into it; else I/O. Nothing
/// is written to `out` on error.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<MergeReport, SweepError> {
    let Some(first_dir) = inputs.first() else {
        return Err(SweepError::Merge("give at least one shard directory".to_owned()));
    };
    let canon = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let out_canon = canon(out);
    let mut manifests: Vec<Manifest> = Vec::with_capacity(inputs.len());
    for dir in inputs {
        if canon(dir) == out_canon {
            return Err(SweepError::OutDir {
                dir: out.to_path_buf(),
                message: "is also an input: merge into another directory".to_owned(),
            });
        }
        let m = Manifest::read(dir)?.ok_or_else(|| {
            SweepError::Merge(format!(
                "{}: not a sweep output directory (no {}): did its shard start?",
                dir.display(),
                journal::MANIFEST
            ))
        })?;
        if let Some(first) = manifests.first()
            && (first.fingerprint != m.fingerprint || first.runs != m.runs)
        {
            return Err(SweepError::Merge(format!(
                "{} holds another sweep than {} (from {} vs {}: the spec, base scenario or seeds differ)",
                dir.display(),
                first_dir.display(),
                m.spec,
                first.spec
            )));
        }
        manifests.push(m);
    }
    let manifest = &manifests[0];

    let mut all: BTreeMap<usize, (usize, Record)> = BTreeMap::new();
    let mut duplicates: Vec<(String, usize, usize)> = Vec::new();
    for (i, dir) in inputs.iter().enumerate() {
        let (records, _) = journal::read_journal(&dir.join(JOURNAL))?;
        // within a directory the last record of a run wins (a retried run)
        let mut mine: BTreeMap<usize, Record> = BTreeMap::new();
        for r in records.into_iter().filter(|r| r.index < manifest.runs) {
            mine.insert(r.index, r);
        }
        for (index, r) in mine {
            match all.get(&index) {
                Some((j, _)) => duplicates.push((r.run.clone(), *j, i)),
                None => {
                    all.insert(index, (i, r));
                }
            }
        }
    }
    if let Some((run, a, b)) = duplicates.first() {
        return Err(SweepError::Merge(format!(
            "{} run(s) present in two inputs, e.g. run {run} in both {} and {}: each run must be in exactly one shard",
            duplicates.len(),
            inputs[*a].display(),
            inputs[*b].display()
        )));
    }
    if all.len() < manifest.runs {
        let width = manifest.runs.saturating_sub(1).to_string().len().max(4);
        let missing: Vec<String> =
            (0..manifest.runs).filter(|i| !all.contains_key(i)).map(|i| format!("{i:0width$}")).collect();
        return Err(SweepError::Merge(format!(
            "{} of {} runs missing from the inputs: {} (did every shard finish? rerun its command to complete it)",
            missing.len(),
            manifest.runs,
            some_ids(missing.iter().map(String::as_str))
        )));
    }

    std::fs::create_dir_all(out).map_err(io_err(out))?;
    // no sweep or other merge writes into `out` meanwhile (held to the end)
    let _lock = DirLock::acquire(out)?;
    wallfollow_fsio::remove_stale_temporaries(out);
    if let Some(old) = Manifest::read(out)?
        && old.fingerprint != manifest.fingerprint
    {
        return Err(SweepError::OutDir {
            dir: out.to_path_buf(),
            message: format!("holds another sweep (from {}): merge into another directory", old.spec),
        });
    }
    let records: Vec<&Record> = all.values().map(|(_, r)| r).collect();
    let mut lines = Vec::new();
    for r in &records {
        serde_json::to_writer(&mut lines, r).map_err(|e| SweepError::Other(e.to_string()))?;
        lines.push(b'\n');
    }
    journal::write_atomic(&out.join(JOURNAL), &lines)?;
    journal::write_tables(out, &records, &manifest.params, &manifest.robots)?;
    let merged = Manifest { shard: "0/1".to_owned(), ..manifest.clone() };
    merged.write(out)?;
    Ok(MergeReport {
        runs: records.len(),
        failed: records.iter().filter(|r| r.status == Status::Failed).count(),
        results: out.join(journal::RESULTS),
    })
}
