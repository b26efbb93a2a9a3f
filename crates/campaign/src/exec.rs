//! Running a sweep (or one shard of it) in parallel, resuming from the journal.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::journal::{self, JOURNAL, Journal, Manifest, Record, Status};
use super::lock::DirLock;
use super::spec::{Shard, Spec};
use super::{SweepError, io_err};
use wallfollow_experiment::run::{self, RunError, RunOptions, RunResult};
use wallfollow_experiment::scenario::Scenario;

/// How to run a sweep.
#[derive(Debug, Clone, Copy)]
pub struct SweepOptions {
    /// Runs at a time (worker threads), >= 1; values above
    /// [`max_parallelism`](crate::max_parallelism) are reduced to it.
    pub jobs: usize,
    /// The slice of the sweep to run.
    pub shard: Shard,
    /// Keep each run's full outputs in `DIR/runs/<id>/`.
    pub keep_runs: bool,
    /// Run again the runs the journal records as failed.
    pub retry_failed: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        let jobs = std::thread::available_parallelism().map_or(1, usize::from);
        SweepOptions { jobs, shard: Shard::ALL, keep_runs: false, retry_failed: false }
    }
}

/// What a sweep did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Runs in this shard.
    pub runs: usize,
    /// Runs found finished in the journal and skipped.
    pub skipped: usize,
    /// Runs run now.
    pub ran: usize,
    /// Runs recorded as failed, in all of results.csv (earlier ones included).
    pub failed: usize,
    /// Grid points whose scenario is invalid (their runs are recorded as failed),
    /// with the error.
    pub invalid_points: Vec<(usize, String)>,
    /// The results file.
    pub results: PathBuf,
    /// Wall-clock seconds of the whole call.
    pub wall_s: f64,
    /// Seconds spent simulating, summed over the runs run now.
    pub sim_s: f64,
    /// Seconds spent building scenarios, summed over the runs run now.
    pub setup_s: f64,
}

/// Hears how a sweep goes; called from worker threads.
pub trait Progress: Sync {
    /// Before the first run: runs in the shard, and how many are already done.
    fn start(&self, _runs: usize, _done: usize) {}
    /// A run finished and is in the journal.
    fn finished(&self, _record: &Record) {}
    /// A warning for the user (invalid grid points, unreadable journal lines).
    fn warn(&self, _message: &str) {}
    /// After the last run.
    fn end(&self) {}
}

/// Says nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Progress for Quiet {}

/// Runs a scenario: the real thing ([`run::simulate`], or [`run::run_to_dir`] to keep
/// the outputs); tests substitute one that panics.
pub(crate) type Runner = dyn Fn(&Scenario, Option<&Path>) -> Result<RunResult, RunError> + Sync;

fn real_runner(s: &Scenario, dir: Option<&Path>) -> Result<RunResult, RunError> {
    match dir {
        Some(d) => {
            run::run_to_dir(s, d, RunOptions { threads: 1, logs: true, plots: true, ..Default::default() })
        }
        None => run::simulate(s, 1),
    }
}

/// Runs the runs of `opts.shard` that `out`'s journal does not hold, `opts.jobs` at a
/// time, appending each to the journal as it finishes and rewriting results.csv
/// (atomically) now and then and at the end.
///
/// Every grid point is validated first ([`Spec::validate`]): a bad path or a value
/// of the wrong type stops everything before any run starts or anything is written.
///
/// # Errors
/// Input errors ([`SweepError::is_input`]): the spec or `out` (which holds another
/// sweep or shard); else I/O. Failed runs are not errors: they are counted in
/// [`SweepReport::failed`].
pub fn run_sweep(
    spec: &Spec,
    out: &Path,
    opts: &SweepOptions,
    progress: &dyn Progress,
) -> Result<SweepReport, SweepError> {
    run_with(spec, out, opts, progress, &real_runner)
}

/// What the journal writer keeps.
struct Writer<'a> {
    journal: Journal,
    records: BTreeMap<usize, Record>,
    out: &'a Path,
    manifest: &'a Manifest,
    last_tables: Instant,
    tables_cost: Duration,
}

impl Writer<'_> {
    /// Makes a batch of records durable (one write, one `fsync`), then counts them
    /// as done, and rewrites results.csv now and then: at most once a second, and
    /// never spending more than a tenth of the time on it.
    fn commit(&mut self, batch: Vec<Record>, progress: &dyn Progress) -> Result<(), SweepError> {
        self.journal.append_all(&batch)?;
        for r in batch {
            progress.finished(&r);
            self.records.insert(r.index, r);
        }
        if self.last_tables.elapsed() > Duration::from_secs(1).max(self.tables_cost * 10) {
            let t = Instant::now();
            write_tables(self.out, self.manifest, &self.records)?;
            self.tables_cost = t.elapsed();
            self.last_tables = Instant::now();
        }
        Ok(())
    }
}

pub(crate) fn run_with(
    spec: &Spec,
    out: &Path,
    opts: &SweepOptions,
    progress: &dyn Progress,
    runner: &Runner,
) -> Result<SweepReport, SweepError> {
    let t0 = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.clamp(1, crate::max_parallelism()))
        .thread_name(|i| format!("sweep-{i}"))
        .build()
        .map_err(|e| SweepError::Other(format!("cannot start {} worker threads: {e}", opts.jobs)))?;
    let invalid_points = pool.install(|| spec.validate())?;

    let manifest = Manifest {
        format: 1,
        fingerprint: spec.fingerprint(),
        spec: spec.path.display().to_string(),
        base: spec.base_path.display().to_string(),
        runs: spec.runs(),
        shard: opts.shard.to_string(),
        params: spec.params.iter().map(|p| p.path.clone()).collect(),
        robots: spec.robots.clone(),
    };
    let _lock = prepare_dir(out, &manifest)?;
    for (_, message) in &invalid_points {
        progress.warn(&format!("invalid grid point, its runs are recorded as failed: {message}"));
    }

    let (journal, found, bad) = Journal::open(&out.join(JOURNAL))?;
    if bad > 0 {
        progress.warn(&format!("{bad} unreadable line(s) in {JOURNAL} skipped: those runs run again"));
    }
    let mut records = BTreeMap::new();
    for r in found {
        // the manifest matched, so records describe runs of this sweep; keep the
        // last record of each run
        if r.index < spec.runs() && opts.shard.contains(r.index) && r.seed == spec.plan(r.index).seed {
            records.insert(r.index, r);
        }
    }
    let mine: Vec<usize> = (0..spec.runs()).filter(|&i| opts.shard.contains(i)).collect();
    let pending: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|i| match records.get(i) {
            None => true,
            Some(r) => opts.retry_failed && r.status == Status::Failed,
        })
        .collect();
    let skipped = mine.len() - pending.len();
    write_tables(out, &manifest, &records)?;

    let host = journal::host_name();
    let runs_dir = opts.keep_runs.then(|| out.join("runs"));
    progress.start(mine.len(), skipped);
    // Workers hand finished runs to one writer thread, which appends whatever has
    // arrived in one write and one fsync (group commit): a worker never waits for
    // the disk, and a crash loses at most the runs not yet written, which run again.
    let (tx, rx) = mpsc::channel::<Record>();
    let stop = AtomicBool::new(false);
    let mut writer = Writer {
        journal,
        records,
        out,
        manifest: &manifest,
        last_tables: Instant::now(),
        tables_cost: Duration::ZERO,
    };
    let (written, ran) = std::thread::scope(|scope| {
        let stop = &stop;
        let handle = scope.spawn(move || {
            let mut result = Ok(());
            while let Ok(first) = rx.recv() {
                let mut batch = vec![first];
                batch.extend(rx.try_iter());
                if let Err(e) = writer.commit(batch, progress) {
                    stop.store(true, Ordering::Relaxed);
                    result = Err(e);
                    break;
                }
            }
            (writer, result)
        });
        let ran = pool.install(|| {
            pending.par_iter().try_for_each_init(PointCache::default, |cache, &index| {
                if stop.load(Ordering::Relaxed) {
                    return Err(());
                }
                let record = execute(spec, index, cache, runs_dir.as_deref(), &host, runner);
                tx.send(record).map_err(|_| ())
            })
        });
        drop(tx);
        let written = handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (written, ran)
    });
    progress.end();
    let (writer, result) = written;
    write_tables(out, &manifest, &writer.records)?;
    result?;
    ran.map_err(|()| SweepError::Other("the journal writer stopped".to_owned()))?;

    let records = writer.records;
    let fresh: Vec<&Record> = pending.iter().filter_map(|i| records.get(i)).collect();
    Ok(SweepReport {
        runs: mine.len(),
        skipped,
        ran: pending.len(),
        failed: records.values().filter(|r| r.status == Status::Failed).count(),
        invalid_points,
        results: out.join(journal::RESULTS),
        wall_s: t0.elapsed().as_secs_f64(),
        sim_s: fresh.iter().map(|r| r.sim_s).sum(),
        setup_s: fresh.iter().map(|r| r.setup_s).sum(),
    })
}

/// Creates `out`, locks it (so no other sweep writes into it; held until the
/// returned lock is dropped), checks that it holds this sweep and shard (or nothing
/// yet) and writes the manifest.
fn prepare_dir(out: &Path, manifest: &Manifest) -> Result<DirLock, SweepError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let lock = DirLock::acquire(out)?;
    // only now: the temporaries of a sweep that holds the lock are not stale
    wallfollow_fsio::remove_stale_temporaries(out);
    check_dir(out, manifest)?;
    Ok(lock)
}

/// Checks that `out` holds this sweep and shard (or nothing yet) and writes the manifest.
fn check_dir(out: &Path, manifest: &Manifest) -> Result<(), SweepError> {
    match Manifest::read(out)? {
        Some(old) if old.fingerprint != manifest.fingerprint => Err(SweepError::OutDir {
            dir: out.to_path_buf(),
            message: format!(
                "holds another sweep (from {}; the spec, its base scenario or the seeds differ): \
                 use another --out, or delete this directory to start over",
                old.spec
            ),
        }),
        Some(old) if old.shard != manifest.shard => Err(SweepError::OutDir {
            dir: out.to_path_buf(),
            message: format!(
                "holds shard {} of this sweep, not {}: give each shard its own --out",
                old.shard, manifest.shard
            ),
        }),
        Some(old) if old == *manifest => Ok(()),
        Some(_) => manifest.write(out),
        None if out.join(JOURNAL).exists() => Err(SweepError::OutDir {
            dir: out.to_path_buf(),
            message: format!("has a {JOURNAL} but no {}: not a sweep directory", journal::MANIFEST),
        }),
        None => manifest.write(out),
    }
}

fn write_tables(
    out: &Path,
    manifest: &Manifest,
    records: &BTreeMap<usize, Record>,
) -> Result<(), SweepError> {
    let all: Vec<&Record> = records.values().collect();
    journal::write_tables(out, &all, &manifest.params, &manifest.robots)
}

/// The scenario of the grid point a worker ran last: the runs of a point differ
/// only in their seed, and consecutive runs mostly share a point, so the base text is
/// parsed and validated once per point and worker, not once per run.
#[derive(Default)]
struct PointCache(Option<(usize, Result<Scenario, String>)>);

impl PointCache {
    /// The scenario of `point` with `seed`: that of [`Spec::scenario`] (the seed only
    /// sets `world.seed`; a unit test checks that the two agree).
    fn get(&mut self, spec: &Spec, point: usize, seed: u64) -> Result<Scenario, String> {
        if !matches!(&self.0, Some((p, _)) if *p == point) {
            self.0 = Some((point, spec.scenario(point, seed).map_err(|e| e.to_string())));
        }
        let (_, cached) = self.0.as_ref().expect("just filled");
        cached.clone().map(|mut s| {
            s.world.seed = seed;
            s
        })
    }
}

/// Runs one run and describes how it went (never panics: a panic is a failure).
fn execute(
    spec: &Spec,
    index: usize,
    cache: &mut PointCache,
    runs_dir: Option<&Path>,
    host: &str,
    runner: &Runner,
) -> Record {
    let plan = spec.plan(index);
    let mut setup_s = 0.0;
    let mut sim_s = 0.0;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let t = Instant::now();
        let s = cache.get(spec, plan.point, plan.seed)?;
        setup_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let dir = runs_dir.map(|d| d.join(&plan.id));
        let result = runner(&s, dir.as_deref()).map_err(|e| format!("run failed: {e}"));
        sim_s = t.elapsed().as_secs_f64();
        result
    }));
    let (status, error, metrics) = match outcome {
        Ok(Ok(result)) => (Status::Ok, None, journal::metrics_of(&result.summary.to_value())),
        Ok(Err(e)) => (Status::Failed, Some(e), Default::default()),
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".to_owned());
            (Status::Failed, Some(format!("panicked: {msg}")), Default::default())
        }
    };
    let error = error.map(|e| e.lines().map(str::trim).collect::<Vec<_>>().join("; "));
    Record {
        run: plan.id,
        index,
        seed: plan.seed,
        params: spec.labels(plan.point),
        status,
        error,
        metrics,
        host: host.to_owned(),
        setup_s,
        sim_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("wallfollow-exec-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn spec(dir: &Path, grid: &str) -> Spec {
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig4.toml");
        let text = format!(
            "base = {:?}\nseeds = [1, 2]\n[set]\n\"experiment.duration_s\" = 0.5\n[grid]\n{grid}\n",
            base.display().to_string()
        );
        let p = dir.join("spec.toml");
        fs::write(&p, text).unwrap();
        Spec::load(&p).unwrap()
    }

    #[test]
    fn a_grid_varies_the_gated_trackers_gate() {
        // the beyond-paper follower's tunables are scenario fields, so a grid names them
        let d = tmp("gate");
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
        let text = format!(
            "base = {:?}\nseeds = [1]\n[set]\n\"experiment.duration_s\" = 0.2\n\
             \"robots.follower.track.mirror_filter\" = \"gated\"\n\
             [grid]\n\"robots.follower.track.tracker.gate\" = [4.0, 12.0, -1.0]\n",
            base.display().to_string()
        );
        let p = d.join("spec.toml");
        fs::write(&p, text).unwrap();
        let s = Spec::load(&p).unwrap();
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let seen_by_runner = std::sync::Arc::clone(&seen);
        let runner = move |sc: &Scenario, _: Option<&Path>| -> Result<RunResult, RunError> {
            for r in &sc.robots {
                if let wallfollow_experiment::scenario::ControllerSpec::Track(f) = &r.controller {
                    let t = match f {
                        wallfollow_experiment::scenario::FollowerSpec::Pursuit(p) => p.follower.tracker,
                        wallfollow_experiment::scenario::FollowerSpec::Path(p) => p.follower.tracker,
                    };
                    seen_by_runner.lock().unwrap().push(t.gate);
                }
            }
            run::simulate(sc, 1)
        };
        let out = d.join("out");
        let rep = run_with(&s, &out, &SweepOptions::default(), &Quiet, &runner).unwrap();
        assert_eq!((rep.runs, rep.failed, rep.invalid_points.len()), (3, 1, 1));
        let mut gates = seen.lock().unwrap().clone();
        gates.sort_by(f64::total_cmp);
        gates.dedup();
        assert_eq!(gates, [4.0, 12.0]);
        let csv = fs::read_to_string(out.join("results.csv")).unwrap();
        assert!(csv.starts_with("run,robots.follower.track.tracker.gate,seed,"), "{csv}");
        assert!(csv.contains("robots.follower.track.tracker.gate: must be"), "{csv}");
    }

    #[test]
    fn panics_and_invalid_points_are_recorded_not_fatal() {
        let d = tmp("panic");
        let s = spec(&d, "\"robots.leader.wall_follow.distance_m\" = [0.05, -1.0, 0.06]");
        let runner = |sc: &Scenario, _: Option<&Path>| -> Result<RunResult, RunError> {
            if sc.world.seed == 2 {
                panic!("injected for seed 2");
            }
            run::simulate(sc, 1)
        };
        let opts = SweepOptions { jobs: 2, ..SweepOptions::default() };
        let out = d.join("out");
        let rep = run_with(&s, &out, &opts, &Quiet, &runner).unwrap();
        assert_eq!((rep.runs, rep.ran, rep.skipped), (6, 6, 0));
        // seed 2 panics at the two valid points; both runs of the invalid point fail
        assert_eq!(rep.failed, 4);
        assert_eq!(rep.invalid_points.len(), 1);
        let csv = fs::read_to_string(out.join("results.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows.len(), 7);
        assert!(
            rows[0].starts_with("run,robots.leader.wall_follow.distance_m,seed,leader.")
                && rows[0].ends_with(",status,error"),
            "{}",
            rows[0]
        );
        assert!(rows[1].starts_with("0000,0.05,1,") && rows[1].ends_with(",ok,"), "{}", rows[1]);
        assert!(
            rows[2].starts_with("0001,0.05,2,") && rows[2].ends_with(",failed,panicked: injected for seed 2")
        );
        assert!(
            rows[3].starts_with("0002,-1.0,1,")
                && rows[3].contains(",failed,")
                && rows[3].contains("distance_m"),
            "{}",
            rows[3]
        );
        // a second call retries nothing by default, the failed ones with retry_failed
        let rep = run_with(&s, &out, &opts, &Quiet, &runner).unwrap();
        assert_eq!((rep.ran, rep.skipped, rep.failed), (0, 6, 4));
        let again = SweepOptions { retry_failed: true, ..opts };
        let rep = run_with(&s, &out, &again, &Quiet, &|sc, dir| real_runner(sc, dir)).unwrap();
        assert_eq!((rep.ran, rep.skipped, rep.failed), (4, 2, 2));
        let csv2 = fs::read_to_string(out.join("results.csv")).unwrap();
        assert_eq!(csv2.lines().count(), 7, "no duplicates after a retry");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn cached_scenarios_equal_fresh_ones() {
        let d = tmp("cache");
        let s = spec(&d, "\"robots.leader.wall_follow.distance_m\" = [0.05, 0.06]");
        let mut cache = PointCache::default();
        for (point, seed) in [(0, 1), (0, 2), (1, 2), (1, 1), (0, 7)] {
            assert_eq!(
                cache.get(&s, point, seed).unwrap(),
                s.scenario(point, seed).unwrap(),
                "{point} {seed}"
            );
        }
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn out_dir_of_another_sweep_or_shard_is_refused() {
        let d = tmp("outdir");
        let a = spec(&d, "\"robots.leader.wall_follow.distance_m\" = [0.05]");
        let out = d.join("out");
        let opts = SweepOptions { jobs: 1, ..SweepOptions::default() };
        run_sweep(&a, &out, &opts, &Quiet).unwrap();
        let other = SweepOptions { shard: Shard { k: 0, n: 2 }, ..opts };
        let e = run_sweep(&a, &out, &other, &Quiet).unwrap_err();
        assert!(e.is_input() && e.to_string().contains("holds shard 0/1"), "{e}");
        let b = spec(&d, "\"robots.leader.wall_follow.distance_m\" = [0.06]");
        let e = run_sweep(&b, &out, &opts, &Quiet).unwrap_err();
        assert!(e.is_input() && e.to_string().contains("another sweep"), "{e}");
        let _ = fs::remove_dir_all(&d);
    }
}
