//! The job list of a CV run: each job is one `nanou train` invocation.
//!
//! Teachers come first (one per fold); a student job depends on its fold's teacher and, with
//! `--score-out`, writes its result file as its very last step, so "result exists" means
//! "job done". Every command carries `--continue`, so running it again (a re-submitted
//! cluster job) returns at once when done and resumes otherwise. The same list drives local
//! parallel runs and `nanou cv --plan` (JSON, or Slurm scripts), so all run exactly the same
//! commands.

use std::path::{Path, PathBuf};

use crate::cv::grid::GridPoint;
use crate::cv::paths::CvPaths;

/// What a job trains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JobKind {
    /// The fold's BU-Net teacher.
    Teacher,
    /// A Nano-U student at one (T, α), scored on the fold.
    Student(GridPoint),
}

/// One job.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// Unique id: `teacher_fold<i>` or `<T_a>_fold<i>`.
    pub id: String,
    /// Teacher or student.
    pub kind: JobKind,
    /// Fold index.
    pub fold: usize,
    /// Ids of the jobs that must finish first.
    pub depends_on: Vec<String>,
    /// The training folder (holds `last.ckpt` while unfinished).
    pub out_dir: PathBuf,
    /// The result file a student job writes last; `None` for teachers.
    pub result: Option<PathBuf>,
    /// Arguments after the program name (`train teacher --data …`).
    pub args: Vec<String>,
}

fn path_arg(p: &Path) -> String {
    p.display().to_string()
}

/// Quotes an argument for a POSIX shell when it needs it.
pub(crate) fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain { s.to_string() } else { format!("'{}'", s.replace('\'', "'\\''")) }
}

impl Job {
    /// The job as one shell command line, e.g. `nanou train teacher --data …`.
    pub fn command_line(&self, program: &str) -> String {
        format!("{} {}", shell_quote(program), self.shell_args())
    }

    /// The arguments, quoted for a shell and joined: the command line after the program.
    pub fn shell_args(&self) -> String {
        self.args.iter().map(|a| shell_quote(a)).collect::<Vec<_>>().join(" ")
    }

    /// The job as JSON (for `--plan`).
    pub fn to_json(&self, program: &str) -> serde_json::Value {
        let (kind, t, a) = match self.kind {
            JobKind::Teacher => ("teacher", None, None),
            JobKind::Student(p) => ("student", Some(p.temperature), Some(p.alpha)),
        };
        serde_json::json!({
            "id": self.id,
            "kind": kind,
            "fold": self.fold,
            "temperature": t,
            "alpha": a,
            "depends_on": self.depends_on,
            "out": self.out_dir,
            "result": self.result,
            "command": self.command_line(program),
        })
    }
}

/// The jobs of a run: `k` teachers, then `grid.len() × k` students (grouped by point), each
/// student after its fold's teacher. `train_args` are appended to every command (e.g.
/// `--config FILE`, `--device cuda`).
pub fn plan_jobs(layout: &CvPaths, k: usize, grid: &[GridPoint], train_args: &[String]) -> Vec<Job> {
    let teacher_id = |i: usize| format!("teacher_fold{i}");
    let mut jobs: Vec<Job> = (0..k)
        .map(|i| {
            let out = layout.teacher_dir(i);
            let mut args: Vec<String> = ["train", "teacher", "--data"].map(String::from).to_vec();
            args.extend([path_arg(&layout.fold_data(i)), "--out".into(), path_arg(&out), "--continue".into()]);
            args.extend(train_args.iter().cloned());
            Job { id: teacher_id(i), kind: JobKind::Teacher, fold: i, depends_on: Vec::new(), out_dir: out, result: None, args }
        })
        .collect();
    for p in grid {
        for i in 0..k {
            let out = layout.student_dir(p, i);
            let result = layout.result(p, i);
            let mut args: Vec<String> = ["train", "student", "--data"].map(String::from).to_vec();
            args.extend([
                path_arg(&layout.fold_data(i)),
                "--out".into(),
                path_arg(&out),
                "--teacher".into(),
                path_arg(&layout.teacher_checkpoint(i)),
                "--temperature".into(),
                p.temperature.to_string(),
                "--alpha".into(),
                p.alpha.to_string(),
                "--score-out".into(),
                path_arg(&result),
                "--continue".into(),
            ]);
            args.extend(train_args.iter().cloned());
            jobs.push(Job {
                id: format!("{}_fold{i}", p.id()),
                kind: JobKind::Student(*p),
                fold: i,
                depends_on: vec![teacher_id(i)],
                out_dir: out,
                result: Some(result),
                args,
            });
        }
    }
    jobs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn teachers_come_first_and_students_depend_on_their_folds_teacher() {
        let layout = CvPaths::new(Path::new("out dir"));
        let grid = GridPoint::grid(&[2.0, 4.0], &[0.5]).unwrap();
        let jobs = plan_jobs(&layout, 2, &grid, &["--config".into(), "c.toml".into()]);
        let ids: Vec<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
        assert_eq!(ids, ["teacher_fold0", "teacher_fold1", "T2_a0.5_fold0", "T2_a0.5_fold1", "T4_a0.5_fold0", "T4_a0.5_fold1"]);
        for (pos, j) in jobs.iter().enumerate() {
            for d in &j.depends_on {
                let dep = jobs.iter().position(|x| &x.id == d).expect("dependency exists");
                assert!(dep < pos, "{} listed before its dependency {d}", j.id);
                assert_eq!(jobs[dep].fold, j.fold);
            }
        }
        let cmd = jobs[3].command_line("nanou");
        assert!(cmd.starts_with("nanou train student --data 'out dir/folds/fold1' "), "{cmd}");
        assert!(cmd.contains("--teacher 'out dir/teachers/fold1/best.ckpt'"), "{cmd}");
        assert!(cmd.contains("--temperature 2 --alpha 0.5 --score-out 'out dir/results/T2_a0.5_fold1.json' --continue"), "{cmd}");
        assert!(cmd.ends_with("--config c.toml"), "{cmd}");
        assert_eq!(jobs[0].command_line("nanou"), "nanou train teacher --data 'out dir/folds/fold0' --out 'out dir/teachers/fold0' --continue --config c.toml");
    }
}
