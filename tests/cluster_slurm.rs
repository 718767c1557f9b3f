//! The cluster path on a real Slurm: a one-node cluster (`cluster/one-node.sh`,
//! Debian's slurm-wlm and munge, everything under a temporary directory, its
//! own ports) runs the job scripts of `cluster/` that docs/cluster.md shows:
//!
//! 1. the CI grid as a 4-task precompute array plus the dependent merge: the
//!    merged table is byte-identical to one `precompute` process;
//! 2. `render --frames 1..8 --shard i/4` of the stratocumulus: every frame is
//!    byte-identical to the same frame rendered alone (`--time k/24`);
//! 3. a precompute task cancelled (`scancel`) after its first checkpoint and
//!    rerun with `cluster/retry-shard.sh` resumes the cells it had and ends
//!    byte-identical to the uninterrupted shard; the merge job, whose afterok
//!    the cancel broke, runs after the rerun;
//! 4. the cluster shuts down and no daemon of it is left, even when an
//!    assertion fails (the guard's Drop stops it).
//!
//! Without Slurm and munge installed (or not as root) the test says it is
//! skipped and why; with `CI` set it fails instead.

use std::collections::BTreeMap;
use std::io::Write;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use cloudref::transport::TransportTable;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn cloudref() -> &'static str {
    env!("CARGO_BIN_EXE_cloudref")
}

/// The daemons live in /usr/sbin, which a user's PATH may lack.
fn path_env() -> String {
    let p = std::env::var("PATH").unwrap_or_default();
    format!("{p}:/usr/sbin:/sbin:/usr/bin:/bin")
}

const TOOLS: [&str; 9] = [
    "munged",
    "mungekey",
    "slurmctld",
    "slurmd",
    "sbatch",
    "squeue",
    "scontrol",
    "scancel",
    "sinfo",
];

/// Why the cluster cannot run here, if it cannot.
fn missing_prerequisite() -> Option<String> {
    let path = path_env();
    let missing: Vec<&str> = TOOLS
        .iter()
        .copied()
        .filter(|t| !std::env::split_paths(&path).any(|d| d.join(t).is_file()))
        .collect();
    if !missing.is_empty() {
        return Some(format!(
            "{} not found: install Slurm and munge with `apt-get install -y slurm-wlm munge`",
            missing.join(", ")
        ));
    }
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let root_uid = status
        .lines()
        .find(|l| l.starts_with("Uid:"))
        .and_then(|l| l.split_whitespace().nth(1))
        == Some("0");
    if !root_uid {
        return Some("the one-node cluster runs its daemons as root: run the test as root".into());
    }
    None
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Two TCP ports nobody listens on (held together so that they differ).
fn free_ports() -> (u16, u16) {
    let a = TcpListener::bind("0.0.0.0:0").expect("bind a free port");
    let b = TcpListener::bind("0.0.0.0:0").expect("bind a free port");
    (
        a.local_addr().expect("port").port(),
        b.local_addr().expect("port").port(),
    )
}

/// Live (not zombie) processes whose environment holds `marker`.
fn processes_with(marker: &str) -> Vec<u32> {
    let mut v = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return v;
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(env) = std::fs::read(e.path().join("environ")) else {
            continue;
        };
        if !env.split(|b| *b == 0).any(|kv| kv == marker.as_bytes()) {
            continue;
        }
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        let state = stat
            .rsplit(')')
            .next()
            .and_then(|s| s.split_whitespace().next());
        if state != Some("Z") && pid != std::process::id() {
            v.push(pid);
        }
    }
    v
}

/// A running one-node cluster; dropping it shuts it down.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    ports: (u16, u16),
    running: bool,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let ports = free_ports();
        // from here on, Drop stops whatever part of the cluster came up
        let c = Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
            ports,
            running: true,
        };
        let o = c.script("start", &[&ports.0.to_string(), &ports.1.to_string()]);
        assert!(
            o.status.success(),
            "cluster/one-node.sh start failed:\n{}",
            text(&o)
        );
        c
    }

    fn script(&self, what: &str, args: &[&str]) -> Output {
        Command::new("bash")
            .arg(root().join("cluster/one-node.sh"))
            .arg(what)
            .arg(&self.dir)
            .args(args)
            .env("PATH", path_env())
            .output()
            .expect("run bash")
    }

    /// The marker every daemon of this cluster carries (cluster/one-node.sh).
    fn marker(&self) -> String {
        format!("CLOUDREF_ONE_NODE={}", self.dir.display())
    }

    /// A Slurm client command (or a script of cluster/) pointed at this cluster,
    /// run from the repository root like a user's submission.
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.current_dir(root())
            .env("PATH", path_env())
            .env("SLURM_CONF", &self.conf)
            .env("CLOUDREF", cloudref())
            .env("CPUS_PER_TASK", "1");
        c
    }

    fn run(&self, program: &str, args: &[&str]) -> String {
        let o = self.cmd(program).args(args).output().expect("spawn");
        assert!(
            o.status.success(),
            "{program} {args:?} failed:\n{}",
            text(&o)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// Slurm's view of job `id` (each task of an array): a map per record.
    fn jobs(&self, id: &str) -> Vec<BTreeMap<String, String>> {
        let out = self.run("scontrol", &["--oneliner", "show", "job", id]);
        out.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                l.split_whitespace()
                    .filter_map(|kv| kv.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect()
            })
            .collect()
    }

    /// Waits until none of `ids` is pending or running.
    fn wait(&self, ids: &[&str], what: &str) {
        let deadline = Instant::now() + Duration::from_secs(150);
        loop {
            let out = self.run(
                "squeue",
                &["--noheader", "--format=%i", "--jobs", &ids.join(",")],
            );
            if out.trim().is_empty() {
                return;
            }
            if Instant::now() > deadline {
                let show = self.run("scontrol", &["show", "job"]);
                panic!(
                    "{what}: jobs still queued after 150 s:\n{out}\n{show}\n{}",
                    self.logs()
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Asserts every record of job `id` ended COMPLETED with exit code 0.
    fn assert_completed(&self, id: &str, n: usize, what: &str) -> Vec<BTreeMap<String, String>> {
        let jobs = self.jobs(id);
        assert_eq!(jobs.len(), n, "{what}: {n} records expected: {jobs:?}");
        for j in &jobs {
            assert_eq!(
                (j["JobState"].as_str(), j["ExitCode"].as_str()),
                ("COMPLETED", "0:0"),
                "{what}: {j:?}\n{}",
                self.logs()
            );
        }
        jobs
    }

    fn logs(&self) -> String {
        let mut s = String::new();
        for f in ["log/slurmctld.log", "log/slurmd.log"] {
            let t = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
            let tail: Vec<&str> = t.lines().rev().take(15).collect();
            s += &format!("--- {f} (last lines)\n");
            for l in tail.iter().rev() {
                s += l;
                s += "\n";
            }
        }
        s
    }

    /// Cancels the jobs, stops the daemons and checks none is left.
    fn stop(&mut self) -> Result<(), String> {
        if !self.running {
            return Ok(());
        }
        self.running = false;
        let o = self.script("stop", &[]);
        let left = processes_with(&self.marker());
        if !o.status.success() || !left.is_empty() {
            return Err(format!(
                "cluster/one-node.sh stop: {}; processes left: {left:?}",
                text(&o)
            ));
        }
        Ok(())
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if let Err(e) = self.stop() {
            eprintln!("{e}");
        }
        if std::thread::panicking() {
            eprintln!(
                "the cluster's state and logs are kept in {}",
                self.dir.display()
            );
        }
    }
}

/// A fresh directory of this run (never one another run left behind).
fn temp_dir() -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let d = std::env::temp_dir().join(format!("cloudref-slurm-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&d).expect("create the temporary directory");
    d
}

fn precompute(args: &[&str], out: &Path) {
    let o = Command::new(cloudref())
        .args(["--threads", "2", "precompute"])
        .args(args)
        .arg("-o")
        .arg(out)
        .output()
        .expect("run cloudref");
    assert!(o.status.success(), "precompute {args:?}: {}", text(&o));
}

fn done_cells(path: &Path) -> usize {
    let t = TransportTable::load_any(path).expect("a table");
    t.cells().iter().filter(|c| c.done).count()
}

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The last JSON object a job printed to its log.
fn json_of_log(path: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    t.lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .and_then(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("{}: no JSON summary in\n{t}", path.display()))
}

/// The job ids `cluster/submit-tables.sh` prints: "<array> <merge>".
fn submitted(out: &str) -> (String, String) {
    let mut w = out.split_whitespace();
    match (w.next(), w.next()) {
        (Some(a), Some(m)) => (a.to_string(), m.to_string()),
        _ => panic!("submit-tables.sh printed '{out}'"),
    }
}

/// A grid whose shards take seconds with one thread and checkpoint after
/// every batch of 4 cells (16 cells a shard of 4): long enough to cancel a
/// task between its first checkpoint and its end.
const SLOW_GRID: &str = "phase = \"hg:0.85\"
n_phi_v = 4
n_psi = 3
n_phi_l = 3
n_d = 4
n_t = 4
t_min = 4.0
t_max = 8.0
max_paths = 131072
min_paths = 131072
target_rel_ci = 0.0001
";

#[test]
fn job_arrays_on_a_one_node_slurm() {
    if let Some(why) = missing_prerequisite() {
        if std::env::var_os("CI").is_some_and(|v| !v.is_empty()) {
            panic!("CI runs the Slurm test and it cannot run: {why}");
        }
        // past the test harness's capture, so that a skip is seen
        let _ = writeln!(
            std::io::stderr(),
            "cluster_slurm: skipped: {why} (with CI set this fails)"
        );
        return;
    }
    let dir = temp_dir();
    let mut cluster = Cluster::start(&dir.join("cluster"));

    // 1. the CI grid: a 4-task array, then the merge once all succeeded
    let tables = dir.join("tables");
    let out = cluster.run(
        root()
            .join("cluster/submit-tables.sh")
            .to_str()
            .expect("utf-8"),
        &["ci", "4", tables.to_str().expect("utf-8")],
    );
    let (array, merge) = submitted(&out);
    let single = dir.join("single.ctt");
    precompute(&["--grid", "ci"], &single);
    cluster.wait(&[&array, &merge], "CI grid");
    let tasks = cluster.assert_completed(&array, 4, "precompute array");
    let merged = cluster.assert_completed(&merge, 1, "merge job");
    let last_end = tasks.iter().map(|t| t["EndTime"].clone()).max();
    assert!(
        Some(merged[0]["StartTime"].clone()) >= last_end,
        "the merge ran before its array ended: {merged:?} {tasks:?}"
    );
    let mut sum = 0;
    for i in 0..4 {
        let part = tables.join(format!("parts/transport.ctt.shard-{i}-of-4"));
        let n = done_cells(&part);
        assert!(n > 0 && n < 18, "shard {i} holds {n} of 18 cells");
        sum += n;
    }
    assert_eq!(sum, 18, "the shards cover every cell exactly once");
    assert!(
        bytes(&tables.join("transport.ctt")) == bytes(&single),
        "merged sharded table differs from a single precompute"
    );

    // 2. 8 frames of the stratocumulus over 4 tasks, each as rendered alone
    let scene = root().join("scenes/stratocumulus.toml");
    let frames = dir.join("frames");
    let size = ["--width", "40", "--height", "24"];
    let mut args = vec![
        "--parsable".to_string(),
        "--array=0-3".into(),
        "--cpus-per-task=1".into(),
        format!("--output={}/logs/anim-%a.%A.log", frames.display()),
        root().join("cluster/render.sbatch").display().to_string(),
        scene.display().to_string(),
        "1..8".into(),
        "4".into(),
        frames.display().to_string(),
    ];
    args.extend(size.iter().map(|s| s.to_string()));
    std::fs::create_dir_all(frames.join("logs")).expect("mkdir");
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let anim = cluster.run("sbatch", &refs).trim().to_string();
    let alone = dir.join("alone");
    std::fs::create_dir_all(&alone).expect("mkdir");
    for k in 1..=8u32 {
        let t = (k as f64 / 24.0) as f32;
        let o = Command::new(cloudref())
            .args(["--threads", "2", "render"])
            .arg(&scene)
            .args(size)
            .args(["--time", &t.to_string()])
            .arg("-o")
            .arg(alone.join(format!("{k}.png")))
            .arg("--exr")
            .arg(alone.join(format!("{k}.exr")))
            .output()
            .expect("run cloudref");
        assert!(o.status.success(), "render --time {t}: {}", text(&o));
    }
    cluster.wait(&[&anim], "render array");
    let tasks = cluster.assert_completed(&anim, 4, "render array");
    for t in &tasks {
        let i: u32 = t["ArrayTaskId"].parse().expect("task id");
        let log = frames.join(format!("logs/anim-{i}.{anim}.log"));
        let got: Vec<u64> = json_of_log(&log)["frames"]
            .as_array()
            .expect("frames")
            .iter()
            .filter_map(|f| f["frame"].as_u64())
            .collect();
        assert_eq!(got, [1 + i as u64, 5 + i as u64], "task {i}: round robin");
    }
    for k in 1..=8u32 {
        for ext in ["png", "exr"] {
            let sharded = frames.join(format!("stratocumulus.{k:04}.{ext}"));
            assert!(
                bytes(&sharded) == bytes(&alone.join(format!("{k}.{ext}"))),
                "frame {k} ({ext}) of the sharded job differs from the frame rendered alone"
            );
        }
    }

    // 3. cancel a task after its first checkpoint, rerun it, compare
    let grid = dir.join("slow-grid.toml");
    std::fs::write(&grid, SLOW_GRID).expect("write the grid");
    let grid_s = grid.to_str().expect("utf-8");
    let resumed = dir.join("resumed");
    let out = cluster
        .cmd(
            root()
                .join("cluster/submit-tables.sh")
                .to_str()
                .expect("utf-8"),
        )
        .env("CHECKPOINT_EVERY_S", "0")
        .args([grid_s, "4", resumed.to_str().expect("utf-8")])
        .output()
        .expect("spawn");
    assert!(out.status.success(), "submit-tables.sh: {}", text(&out));
    let (array, merge) = submitted(&String::from_utf8_lossy(&out.stdout));
    let part0 = resumed.join("parts/transport.ctt.shard-0-of-4");
    let deadline = Instant::now() + Duration::from_secs(120);
    while !part0.exists() {
        assert!(
            Instant::now() < deadline,
            "no checkpoint of shard 0 in 120 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let task0 = format!("{array}_0");
    cluster.run("scancel", &[&task0]);
    cluster.wait(&[&task0], "cancelled task");
    let state = cluster.jobs(&task0)[0]["JobState"].clone();
    assert_eq!(state, "CANCELLED", "task 0 of the slow grid");
    let kept = done_cells(&part0);
    assert!(
        kept > 0 && kept < 16,
        "the cancelled task should leave a partial checkpoint; it holds {kept} of 16 cells"
    );
    let uninterrupted = dir.join("uninterrupted.ctt");
    precompute(&["--grid", grid_s, "--shard", "0/4"], &uninterrupted);
    let out = cluster
        .cmd(
            root()
                .join("cluster/retry-shard.sh")
                .to_str()
                .expect("utf-8"),
        )
        .args([resumed.to_str().expect("utf-8"), "0"])
        .output()
        .expect("spawn");
    assert!(out.status.success(), "retry-shard.sh: {}", text(&out));
    let retry = String::from_utf8_lossy(&out.stdout).trim().to_string();
    cluster.wait(&[&array, &retry, &merge], "slow grid");
    cluster.assert_completed(&retry, 1, "rerun of task 0");
    cluster.assert_completed(&merge, 1, "merge after the rerun");
    let summary = json_of_log(&resumed.join(format!("logs/shard-0.{retry}.log")));
    assert_eq!(
        (
            summary["cells_resumed"].as_u64(),
            summary["cells_computed"].as_u64()
        ),
        (Some(kept as u64), Some(16 - kept as u64)),
        "the rerun resumes the checkpoint's cells and computes the rest: {summary}"
    );
    assert!(
        bytes(&part0) == bytes(&uninterrupted),
        "the cancelled-then-resumed shard differs from the uninterrupted one"
    );
    let remerged = dir.join("remerged.ctt");
    let mut parts: Vec<PathBuf> = vec![uninterrupted.clone()];
    parts.extend((1..4).map(|i| resumed.join(format!("parts/transport.ctt.shard-{i}-of-4"))));
    let o = Command::new(cloudref())
        .arg("merge")
        .args(&parts)
        .arg("-o")
        .arg(&remerged)
        .output()
        .expect("run cloudref");
    assert!(o.status.success(), "merge: {}", text(&o));
    assert!(
        bytes(&resumed.join("transport.ctt")) == bytes(&remerged),
        "the merge job's table differs from the merge of uninterrupted parts"
    );

    // 4. shut down: no daemon of this cluster is left, its ports are free
    let marker = cluster.marker();
    let ports = cluster.ports;
    let r = cluster.stop();
    assert_eq!(r, Ok(()), "shutdown");
    assert_eq!(processes_with(&marker), Vec::<u32>::new(), "daemons left");
    for p in [ports.0, ports.1] {
        assert!(
            std::net::TcpStream::connect(("127.0.0.1", p)).is_err(),
            "port {p} still listens"
        );
    }
    drop(cluster);
    std::fs::remove_dir_all(&dir).ok();
}

/// docs/cluster.md shows the job scripts as they are (the ones the test above
/// runs) and names every file of `cluster/`.
#[test]
fn docs_show_the_job_scripts_verbatim() {
    let doc = std::fs::read_to_string(root().join("docs/cluster.md")).expect("docs/cluster.md");
    for script in ["precompute.sbatch", "merge.sbatch", "render.sbatch"] {
        let text = std::fs::read_to_string(root().join("cluster").join(script)).expect("script");
        assert!(
            doc.contains(&format!("```bash\n{text}```")),
            "docs/cluster.md does not show cluster/{script} as it is"
        );
    }
    let mut files: Vec<String> = std::fs::read_dir(root().join("cluster"))
        .expect("cluster/")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files.len(), 6, "{files:?}");
    for f in files {
        assert!(
            doc.contains(&format!("`cluster/{f}`")),
            "docs/cluster.md does not name cluster/{f}"
        );
    }
}
