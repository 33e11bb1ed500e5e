//! The job list as Slurm batch scripts (`nanou cv --plan --format slurm`).
//!
//! One job array trains the fold teachers (task i = fold i). Each (T, α) point gets an array
//! of its students over the same task ids, submitted with `--dependency=aftercorr` on the
//! teachers: Slurm's per-task `afterok`, so fold i's students start as soon as fold i's teacher
//! succeeded. A last job ranks once every student succeeded. Every task runs its job's
//! `nanou train` command unchanged, and those commands carry `--continue`: a re-submitted
//! array finds finished jobs done (their result files exist) and resumes unfinished ones.

use std::path::Path;

use crate::cv::jobs::{Job, JobKind, shell_quote};
use crate::cv::paths::CvPaths;
use crate::error::{Result, TrainError};

/// What every training task asks of the scheduler.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlurmResources {
    /// `--cpus-per-task`.
    pub cpus_per_task: Option<usize>,
    /// `--mem` (Slurm's syntax: `4G`, `500M`).
    pub mem: Option<String>,
    /// `--gres=gpu:1` (jobs on `--device cuda`).
    pub gpu: bool,
}

/// One file of the script set: its name under `OUT/slurm/` and its text.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    /// File name.
    pub name: String,
    /// Contents.
    pub text: String,
}

/// An array of jobs that share a kind of work, one task per fold.
struct Array<'a> {
    /// Slurm job name and file stem (`teachers`, `T4_a0.5`).
    name: String,
    jobs: Vec<&'a Job>,
}

/// The script set for `jobs`: `teachers.sbatch`, one `students-<T_a>.sbatch` per point,
/// `rank.sbatch` (running `nanou` with `rank_args`) and `submit.sh`, which submits them in
/// order with their dependencies. `program` is the `nanou` executable the tasks run (the
/// `NANOU` environment variable overrides it at submission).
pub fn slurm_scripts(layout: &CvPaths, jobs: &[Job], program: &Path, resources: &SlurmResources, rank_args: &[String]) -> Result<Vec<Script>> {
    check_path("--out", &layout.root)?;
    if let Some(m) = &resources.mem {
        check_mem(m)?;
    }
    let arrays = arrays(jobs)?;
    let nanou = shell_quote(&program.display().to_string());
    let mut scripts = Vec::new();
    for (i, a) in arrays.iter().enumerate() {
        let student = i > 0;
        let what = if student {
            format!("The students at {} of the nanou cv run in {}: task i trains on fold i", a.name, layout.root.display())
        } else {
            format!("The fold teachers of the nanou cv run in {}: task i trains fold i's teacher", layout.root.display())
        };
        let mut head = vec![format!("--job-name=nanou-{}", a.name), format!("--array={}", task_ids(&a.jobs))];
        let log_prefix = if student { format!("{}_fold", a.name) } else { "teacher_fold".to_string() };
        head.push(format!("--output=\"{}\"", layout.logs().join(format!("{log_prefix}%a.log")).display()));
        head.push("--open-mode=append".into());
        head.extend(resource_lines(resources));
        if student {
            head.push("--kill-on-invalid-dep=yes".into());
        }
        let cases: Vec<String> = a.jobs.iter().map(|j| format!("    {}) exec \"$nanou\" {} ;;", j.fold, j.shell_args())).collect();
        let body = format!(
            "case \"${{SLURM_ARRAY_TASK_ID:-}}\" in\n{}\n    *) echo \"no nanou job for array task '${{SLURM_ARRAY_TASK_ID:-}}'\" >&2; exit 2 ;;\nesac\n",
            cases.join("\n")
        );
        scripts.push(Script { name: script_name(a, student), text: batch_script(&what, &head, &nanou, &body) });
    }
    let rank_head = vec![
        "--job-name=nanou-rank".to_string(),
        format!("--output=\"{}\"", layout.logs().join("rank.log").display()),
        "--open-mode=append".into(),
        "--kill-on-invalid-dep=yes".into(),
    ];
    let rank_cmd: Vec<String> = rank_args.iter().map(|a| shell_quote(a)).collect();
    let rank_body = format!("exec \"$nanou\" {}\n", rank_cmd.join(" "));
    let what = format!("Ranks the (T, α) points of the nanou cv run in {} once every student succeeded", layout.root.display());
    scripts.push(Script { name: "rank.sbatch".into(), text: batch_script(&what, &rank_head, &nanou, &rank_body) });
    scripts.push(Script { name: "submit.sh".into(), text: submit_script(layout, &arrays) });
    Ok(scripts)
}

/// Teachers first, then one array per point in plan order; each array must cover the same
/// folds, since `aftercorr` pairs tasks by id.
fn arrays(jobs: &[Job]) -> Result<Vec<Array<'_>>> {
    let mut arrays = vec![Array { name: "teachers".into(), jobs: Vec::new() }];
    for j in jobs {
        match j.kind {
            JobKind::Teacher => arrays[0].jobs.push(j),
            JobKind::Student(p) => match arrays.iter_mut().skip(1).find(|a| a.name == p.id()) {
                Some(a) => a.jobs.push(j),
                None => arrays.push(Array { name: p.id(), jobs: vec![j] }),
            },
        }
    }
    let folds = task_ids(&arrays[0].jobs);
    if let Some(a) = arrays.iter().find(|a| task_ids(&a.jobs) != folds) {
        return Err(TrainError::Config { field: "plan", reason: format!("{} covers folds {} but the teachers {folds}", a.name, task_ids(&a.jobs)) });
    }
    Ok(arrays)
}

fn task_ids(jobs: &[&Job]) -> String {
    jobs.iter().map(|j| j.fold.to_string()).collect::<Vec<_>>().join(",")
}

fn script_name(a: &Array<'_>, student: bool) -> String {
    if student { format!("students-{}.sbatch", a.name) } else { format!("{}.sbatch", a.name) }
}

fn resource_lines(r: &SlurmResources) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(c) = r.cpus_per_task {
        v.push(format!("--cpus-per-task={c}"));
    }
    if let Some(m) = &r.mem {
        v.push(format!("--mem={m}"));
    }
    if r.gpu {
        v.push("--gres=gpu:1".into());
    }
    v
}

fn batch_script(what: &str, head: &[String], nanou: &str, body: &str) -> String {
    let sbatch: String = head.iter().map(|h| format!("#SBATCH {h}\n")).collect();
    format!(
        "#!/bin/bash\n# {what}.\n# Written by `nanou cv --plan --format slurm`; submit the whole set with submit.sh beside it.\n{sbatch}set -eu\nnanou=${{NANOU:-{nanou}}}\n{body}"
    )
}

fn submit_script(layout: &CvPaths, arrays: &[Array<'_>]) -> String {
    let dir = shell_quote(&layout.slurm().display().to_string());
    let mut lines = vec![
        "#!/bin/bash".to_string(),
        format!("# Submits the nanou cv run in {} to Slurm. Run it again after a failure or an", layout.root.display()),
        "# scancel: finished jobs return at once (their results exist), unfinished ones resume.".into(),
        "set -euo pipefail".into(),
        format!("dir={dir}"),
        "submit() { local id; id=$(sbatch --parsable \"$@\"); echo \"${id%%;*}\"; }".into(),
        "teachers=$(submit \"$dir/teachers.sbatch\")".into(),
        "students=()".into(),
    ];
    for a in &arrays[1..] {
        lines.push(format!("students+=(\"$(submit --dependency=aftercorr:\"$teachers\" \"$dir/{}\")\")", script_name(a, true)));
    }
    lines.push("rank=$(submit --dependency=afterok:\"$(IFS=:; echo \"${students[*]}\")\" \"$dir/rank.sbatch\")".into());
    lines.push(format!("logs={}", shell_quote(&layout.logs().display().to_string())));
    lines.push("echo \"submitted: teachers $teachers, students ${students[*]}, ranking $rank; logs in $logs\"".into());
    lines.join("\n") + "\n"
}

/// `#SBATCH --output="…"` takes no escapes, and `%` starts a Slurm file-name pattern.
/// (The program path is only ever inside shell quotes.)
fn check_path(field: &'static str, p: &Path) -> Result<()> {
    let s = p.display().to_string();
    match s.chars().find(|c| matches!(c, '"' | '%' | '\n' | '\r')) {
        Some(c) => Err(TrainError::Config { field, reason: format!("{s} holds {c:?}, which Slurm batch scripts cannot name; use another path") }),
        None => Ok(()),
    }
}

/// Slurm's `--mem`: a whole number with an optional K, M, G or T suffix.
fn check_mem(m: &str) -> Result<()> {
    let digits = m.strip_suffix(['K', 'M', 'G', 'T']).unwrap_or(m);
    if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
        return Err(TrainError::Config { field: "--mem", reason: format!("{m:?} is not a Slurm memory size (e.g. 4G, 500M)") });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cv::grid::GridPoint;
    use crate::cv::jobs::plan_jobs;

    fn scripts(resources: &SlurmResources) -> (Vec<Job>, Vec<Script>) {
        let layout = CvPaths::new(Path::new("/runs/cv"));
        let grid = GridPoint::grid(&[2.0, 4.0], &[0.5]).unwrap();
        let jobs = plan_jobs(&layout, 2, &grid, &["--epochs".into(), "1".into()]);
        let s = slurm_scripts(&layout, &jobs, Path::new("/opt/nanou"), resources, &["cv".into(), "--rank-only".into()]).unwrap();
        (jobs, s)
    }

    fn text<'a>(s: &'a [Script], name: &str) -> &'a str {
        &s.iter().find(|x| x.name == name).unwrap_or_else(|| panic!("no {name}")).text
    }

    #[test]
    fn each_task_runs_its_plan_command_and_students_follow_their_folds_teacher() {
        let (jobs, s) = scripts(&SlurmResources { cpus_per_task: Some(2), mem: Some("4G".into()), gpu: false });
        let names: Vec<&str> = s.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(names, ["teachers.sbatch", "students-T2_a0.5.sbatch", "students-T4_a0.5.sbatch", "rank.sbatch", "submit.sh"]);
        let teachers = text(&s, "teachers.sbatch");
        for line in ["#SBATCH --array=0,1\n", "#SBATCH --output=\"/runs/cv/logs/teacher_fold%a.log\"\n", "#SBATCH --cpus-per-task=2\n", "#SBATCH --mem=4G\n"] {
            assert!(teachers.contains(line), "{line} missing:\n{teachers}");
        }
        assert!(!teachers.contains("gres") && !teachers.contains("kill-on-invalid-dep"), "{teachers}");
        // Task i of an array is exactly the plan's job of fold i, `nanou` aside.
        for j in &jobs {
            let file = match j.kind {
                JobKind::Teacher => "teachers.sbatch".to_string(),
                JobKind::Student(p) => format!("students-{}.sbatch", p.id()),
            };
            let case = format!("    {}) exec \"$nanou\" {} ;;\n", j.fold, j.command_line("nanou").strip_prefix("nanou ").unwrap());
            assert!(text(&s, &file).contains(&case), "{case} missing from {file}");
        }
        let student = text(&s, "students-T4_a0.5.sbatch");
        assert!(student.contains("#SBATCH --output=\"/runs/cv/logs/T4_a0.5_fold%a.log\"\n"), "{student}");
        assert!(student.contains("#SBATCH --kill-on-invalid-dep=yes\n"), "{student}");
        assert!(student.contains("nanou=${NANOU:-/opt/nanou}\n"), "{student}");
        let submit = text(&s, "submit.sh");
        assert_eq!(submit.matches("--dependency=aftercorr:\"$teachers\"").count(), 2, "{submit}");
        assert!(submit.contains("--dependency=afterok:\"$(IFS=:; echo \"${students[*]}\")\" \"$dir/rank.sbatch\""), "{submit}");
        assert!(text(&s, "rank.sbatch").ends_with("exec \"$nanou\" cv --rank-only\n"));
    }

    #[test]
    fn gpu_jobs_ask_for_one_and_bad_sizes_or_paths_are_refused() {
        let (_, s) = scripts(&SlurmResources { gpu: true, ..Default::default() });
        assert!(text(&s, "teachers.sbatch").contains("#SBATCH --gres=gpu:1\n"));
        assert!(!text(&s, "rank.sbatch").contains("gres"), "ranking needs no GPU");
        let layout = CvPaths::new(Path::new("/runs/50%"));
        let err = slurm_scripts(&layout, &[], Path::new("nanou"), &SlurmResources::default(), &[]).unwrap_err().to_string();
        assert!(err.contains("/runs/50%") && err.contains("'%'"), "{err}");
        let layout = CvPaths::new(Path::new("/runs/cv"));
        let mem = SlurmResources { mem: Some("4 GB".into()), ..Default::default() };
        let err = slurm_scripts(&layout, &[], Path::new("nanou"), &mem, &[]).unwrap_err().to_string();
        assert!(err.contains("--mem") && err.contains("4 GB"), "{err}");
    }
}
