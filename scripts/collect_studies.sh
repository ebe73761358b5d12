#!/usr/bin/env bash
# Collect the finished jobs of every study sweep under SWEEPS into this checkout's docs/studies/<study>/jobs,
# rebuild the reports and findings from the records, and commit those files alone; then again every
# INTERVAL seconds (0: once). Run it beside a study queue so that a session or machine that ends loses at
# most INTERVAL seconds of finished jobs, and so that every commit it makes is consistent (records and the
# reports they give). It commits nothing else; an uncommitted edit of a study report is undone (reports are
# rebuilt from the records), other changes in the checkout stay as they are: nothing is staged before its
# own commit (a commit made by hand meanwhile takes none of its files), and docs/planning.md, whose study
# table it rebuilds, is left out of its commit while it holds an edit by hand (that edit's commit takes
# the table too). While the report code (src/ippal/report) holds uncommitted changes it commits nothing, so
# that every committed report comes from committed code; the records are committed the round after.
#
#   bash scripts/collect_studies.sh /work/study/sweeps 600 &   # the queue's sweeps, every 10 minutes
#   bash scripts/collect_studies.sh sweeps                     # once
set -euo pipefail
cd "$(dirname "$0")/.."
sweeps="${1:-sweeps}"
interval="${2:-0}"
[[ -d "$sweeps" ]] || { echo "collect_studies: no sweeps folder $sweeps" >&2; exit 2; }
[[ "$interval" =~ ^[0-9]+$ ]] || { echo "collect_studies: INTERVAL=$interval: expected whole seconds >= 0" >&2; exit 2; }
# shellcheck disable=SC1091
. .venv/bin/activate
export OMP_NUM_THREADS=1 IPPAL_PROGRESS=0 MLFLOW_DISABLE_TELEMETRY=true DO_NOT_TRACK=true DVC_NO_ANALYTICS=1
rebuild_reports() {  # every study report and docs/findings.*, the labelling studies' pixel-cost reports too
    python -m ippal.report.study --all docs/studies > /dev/null || return 1
    local study
    for study in docs/studies/study_labelling*/; do
        python -m ippal.report.study --cost pixels "$study" > /dev/null || return 1
    done
}
while true; do
    for sweep in "$sweeps"/study_*/; do
        [[ -d "$sweep" ]] || continue
        name="$(basename "$sweep")"
        # a sweep with no finished job yet is not an error here; anything else is reported and skipped
        python -m ippal.report.study --collect "$sweep" "docs/studies/$name" > /dev/null \
            || echo "collect_studies: $sweep not collected (its error above)" >&2
    done
    n="$(git status --porcelain --untracked-files=all -- 'docs/studies/*/jobs/*.json' | wc -l)"
    if [[ "$n" -eq 0 ]]; then
        git checkout -q -- 'docs/studies/*/report*'  # a collect rebuilds its study's report: nothing new
    elif [[ -n "$(git status --porcelain --untracked-files=all -- src/ippal/report)" ]]; then
        # the reports would come from code no commit holds: the records wait (in the working tree) until it is
        echo "collect_studies: src/ippal/report holds uncommitted changes: $n records not committed until they are" >&2
    else
        reports=(docs/studies/*/report* docs/findings.md docs/findings.json)
        if git diff --quiet -- docs/planning.md; then
            reports+=(docs/planning.md)
        else
            echo "collect_studies: docs/planning.md holds an edit by hand: its study table is not committed here" >&2
        fi
        if ! rebuild_reports; then
            # the loop goes on: the records wait in the working tree until a rebuild succeeds
            echo "collect_studies: rebuilding the reports failed (its error above): $n records not committed" >&2
        else
            git add docs/studies/*/jobs/*.json "${reports[@]}"
            git commit -q -m "study records: $n collected from $sweeps ($(date +%H:%M)), reports rebuilt" \
                -- docs/studies/*/jobs "${reports[@]}"
            echo "$(date +%H:%M) committed $n records"
        fi
    fi
    [[ "$interval" -gt 0 ]] || break
    sleep "$interval"
done
