#!/usr/bin/env bash
# CI stage: one tiny (T, α) search (2 folds × 2 settings, seconds a job) run two ways, as Slurm job
# arrays on a one-node cluster (scripts/slurm-local.sh) and locally with `--jobs 2`. Fails
# unless both leave byte-identical results/ and ranking.json and print the same ranking table.
# On the way it scancels one running student job and checks that re-submitting the same
# scripts reruns that job only (every other job's files keep their modification times).
# Usage: scripts/slurm-ci.sh NANOU_BINARY
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
nanou=$(realpath "${1:?usage: slurm-ci.sh NANOU_BINARY}")
work=$(mktemp -d /tmp/nanou-slurm-ci.XXXXXX)
cluster=${NANOU_SLURM_DIR:-/tmp/nanou-slurm}
trap 'bash "$root/scripts/slurm-local.sh" stop "$cluster"' EXIT
fail() { echo "slurm-ci: FAIL: $*" >&2; exit 1; }

env_line=$(bash "$root/scripts/slurm-local.sh" start "$cluster")
eval "$env_line"

"$nanou" synth --out "$work/data" --sequences 6 --frames 10 --seed 1 --no-jpeg >/dev/null
# Students train for seconds (the preset says why), so one can be cancelled while it runs.
search=(cv --data "$work/data" --k 2 --temperatures 2 4 --alphas 0.5 --config "$root/tests/fixtures/slurm-ci-train.toml")
run="$work/cluster"

# The last ranking table in a `nanou cv` output (the table, without the timing line after it).
table() { awk '/^rank  point/ {b = ""; on = 1} /^cv done/ {last = b; on = 0} on {b = b $0 ORS} END {printf "%s", last}' "$1"; }
# Waits until the cluster runs no job, then prints "name_task state" for every task of jobs $@
# (the ranking job, no array, as "nanou-rank_-").
settle() {
    local i
    for i in $(seq 600); do
        [[ -z "$(squeue -h -o %i)" ]] && break
        sleep 0.5
    done
    [[ -z "$(squeue -h -o %i)" ]] || fail "jobs still queued after 300 s: $(squeue -h -o '%i %j %T')"
    for id in "$@"; do
        scontrol show job -o "$id" | awk '{
            delete f; for (i = 1; i <= NF; i++) { k = $i; sub(/=.*/, "", k); v = $i; sub(/^[^=]*=/, "", v); f[k] = v }
            print f["JobName"] "_" (("ArrayTaskId" in f) ? f["ArrayTaskId"] : "-"), f["JobState"] }'
    done
}
# Submits the script set; prints its job ids: teachers, the students, rank.
submit() {
    local out
    out=$(bash "$run/slurm/submit.sh")
    sed -E 's/^submitted: teachers ([0-9]+), students ([0-9 ]+), ranking ([0-9]+);.*/\1 \2 \3/' <<<"$out"
}
# Modification times of every result and checkpoint but the victim's, one "path time" a line.
mtimes() {
    (cd "$run" && find results teachers students -name '*.json' -o -name '*.ckpt' | sort | xargs stat -c '%n %.9Y') \
        | grep -v -F -e "results/$victim.json" -e "students/${victim%_fold*}/fold${victim##*_fold}/"
}

echo "slurm-ci: local run, --jobs 2"
"$nanou" "${search[@]}" --out "$work/local" --jobs 2 >"$work/local.out" 2>"$work/local.err" \
    || { cat "$work/local.err" >&2; fail "local nanou cv failed"; }

echo "slurm-ci: Slurm run"
"$nanou" "${search[@]}" --out "$run" --plan --format slurm --cpus-per-task 1 --mem 1G
ids=$(submit)
# Cancel the first student seen running; a tiny job may finish before scancel lands, so try
# the next one until a cancel takes (4 students, 2 at a time).
victim=""
for i in $(seq 1200); do
    running=$(squeue -h -t R -o '%i %j' | awk '$2 ~ /^nanou-T/ {print; exit}')
    if [[ -n "$running" ]]; then
        read -r task name <<<"$running"
        scancel "$task"
        point=${name#nanou-}
        fold=${task#*_}
        sleep 1
        state=$(scontrol show job -o "$task" | grep -o 'JobState=[A-Z_]*' | head -n1)
        if [[ "$state" == JobState=CANCELLED && ! -e "$run/results/${point}_fold$fold.json" ]]; then
            victim="${point}_fold$fold"
            break
        fi
    fi
    [[ -z "$(squeue -h -t PD,R -o %j | grep '^nanou-T')" ]] && break
    sleep 0.1
done
[[ -n "$victim" ]] || fail "no student job could be cancelled while running"
echo "slurm-ci: cancelled $victim while it ran"
# shellcheck disable=SC2086 # ids is a list
states=$(settle $ids)
grep -qx "nanou-rank_- CANCELLED" <<<"$states" || fail "the ranking job was not cancelled with its dependency: $states"
[[ ! -e "$run/ranking.json" ]] || fail "a ranking was written although $victim was cancelled"
[[ $(ls "$run/results" | wc -l) == 3 ]] || fail "expected 3 results after the cancel: $(ls "$run/results")"
before=$(mtimes)

echo "slurm-ci: re-submitting"
ids=$(submit)
# shellcheck disable=SC2086
states=$(settle $ids)
bad=$(grep -v ' COMPLETED$' <<<"$states" || true)
[[ -z "$bad" ]] || fail "jobs that did not complete after re-submitting: $bad"
after=$(mtimes)
[[ "$before" == "$after" ]] || fail "re-submitting rewrote files of finished jobs: $(diff <(echo "$before") <(echo "$after"))"
# Only the victim trained again: every other job of the re-submission said it was done.
for log in "$run"/logs/*_fold*.log; do
    job=$(basename "$log" .log)
    last=$(tac "$log" | grep -m1 -E '^train (teacher|student): |^score on ' || true)
    if [[ "$job" == "$victim" ]]; then
        [[ "$last" == "score on "* ]] || fail "$job was not rerun: $last"
    else
        [[ "$last" == *"done already"* ]] || fail "$job ran again on re-submission: $last"
    fi
done

echo "slurm-ci: comparing with the local run"
diff -r "$work/local/results" "$run/results" || fail "results/ differ between Slurm and --jobs 2"
cmp "$work/local/ranking.json" "$run/ranking.json" || fail "ranking.json differs"
diff <(table "$work/local.out") <(table "$run/logs/rank.log") || fail "the ranking tables differ"
[[ -n "$(table "$run/logs/rank.log")" ]] || fail "no ranking table in $run/logs/rank.log"
echo "slurm-ci: ok ($(ls "$run/results" | wc -l) results byte-identical; the rerun trained $victim only)"
table "$run/logs/rank.log"
rm -rf "$work"
