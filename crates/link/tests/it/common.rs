//! Helpers: a fake robot running on a thread, scratch directories.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;

use wallfollow_experiment::scenario;
use wallfollow_link::fake::{FakeError, FakeOptions, FakeReport, run_fake};
use wallfollow_link::transport::LinkUrl;

/// A fresh directory, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("wallfollow-link-it-{}-{n}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A shipped scenario, loaded with `set` overrides.
pub fn shipped(name: &str, set: &[&str]) -> scenario::Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name);
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let ov = scenario::parse_overrides(&p, &set).unwrap();
    scenario::load(&p, &ov, None).unwrap()
}

/// A fake running on its own thread.
pub struct Running {
    pub urls: Vec<(String, String)>,
    pub stop: Arc<AtomicBool>,
    pub handle: JoinHandle<Result<FakeReport, FakeError>>,
}

impl Running {
    pub fn url(&self, name: &str) -> &str {
        &self.urls.iter().find(|(n, _)| n == name).unwrap().1
    }

    /// Stops it and returns its report.
    pub fn finish(self) -> FakeReport {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap().unwrap()
    }
}

/// Starts the fake on `s` with `robots` (name, url) and waits until it listens.
pub fn start(s: scenario::Scenario, robots: &[(&str, &str)], lockstep: bool, out: &Path) -> Running {
    let opts = FakeOptions {
        robots: robots.iter().map(|(n, u)| (n.to_string(), u.parse::<LinkUrl>().unwrap())).collect(),
        lockstep,
        ..FakeOptions::default()
    };
    start_with(s, opts, out)
}

/// Starts the fake on `s` with `opts` and waits until every robot listens.
pub fn start_with(s: scenario::Scenario, opts: FakeOptions, out: &Path) -> Running {
    let n = opts.robots.len();
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let out = out.to_path_buf();
    let st = Arc::clone(&stop);
    let handle = std::thread::spawn(move || {
        run_fake(&s, &opts, &out, st, |name, url| {
            let _ = tx.send((name.to_owned(), url.to_owned()));
        })
    });
    let urls = (0..n).map(|_| rx.recv().expect("the fake did not start")).collect();
    Running { urls, stop, handle }
}
