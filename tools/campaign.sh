#!/bin/bash
# The study campaign (issue 19; the second study: issue 42) as it runs on a 2-core machine: the
# sweeps of `make reproduce PROFILE=study`, split by `--only` into two lanes that run side by side (two sweeps do 1.59x the
# work of one: results/measurements/concurrency.md). `--only` keeps each run's identity, so a run
# is the same run whichever command trains it (tests/test_sweep.py). Each session restarts it:
# finished runs are skipped, interrupted ones resume from their last checkpoint.
#
#   tools/campaign.sh start      # both lanes in the background; logs in campaign-logs/
#   tools/campaign.sh start 21:10  # the same, the session ending at 21:10 (`date -d`): lanes take
#                                # the runs that can finish before then first (below)
#   tools/campaign.sh stop       # stop both lanes (their runs resume at the next start)
#   tools/campaign.sh status     # the runs not done (running, interrupted, failed), the env steps
#                                # left of each experiment; lanes running?
#   tools/campaign.sh finished   # done run folders with files git has not committed yet (to commit)
#   tools/campaign.sh report     # after committing them: REPORT.md, tables and figures rebuilt from
#                                # a clean clone of HEAD (committed files only), copied back, staged
#   tools/campaign.sh commit     # each finished run committed on its own, then the report rebuilt
#                                # and committed (a run with an unexplained large file is left out)
#   tools/campaign.sh watch      # `commit` every WATCH_S s (300) while a lane runs (`start` starts it);
#                                # its report rebuilds at most every REPORT_EVERY_S s (6 h), and
#                                # with each commit in the last REPORT_FINAL_S s (30 min) of a session
#   tools/campaign.sh prune      # delete the SAC checkpoints of done runs whose files are committed
#                                # (0.6-1.2 GB a run; `start` prunes first: ~90 runs would fill the disk)
#
# The order is the second study's (issue 42): the experts, Door's then Wipe's, with what reads no
# LASER beside them (issue 38's validation runs of the online LASER, OSC, the damped door's original
# space); then issue 41's selection of the LASER space's settings (laser_fits, laser_space), each
# task's runs once its expert is chosen (each task's choice is made when its own seeds have
# finished: Door's selection runs need not wait the ~16 h of Wipe's experts). Both lanes run the
# same list, `rest`: a run one lane is executing, the other leaves alone (laser_lib.sweep:
# run.lock) and moves on. A sweep refuses a LASER run while its task's expert choice is pending (or names another seed than its params file), so a
# lane that reaches one too early skips that sweep with that message; the lane passes over the rest
# again while passes finish runs or the other lane runs (`settle`). The LASER runs of the claims
# are in the list too: a sweep refuses them until issue 41's choice is written into their params
# files (laser_lib.sweep_checks.check_space_choice).
#
# A session's hard end kills the lanes, and a new machine has only what git holds: a run cut off
# there starts again from 0 on it (its checkpoints are git-ignored). So with a session end (`start
# UNTIL`, kept in campaign-logs/until) each pass over the rest first takes only the runs that can
# finish before it (`--max-steps-left`: budget less the newest checkpoint's step; one run a sweep
# call, the time left recomputed before each), and only when none is left the others, in the same
# order (a run cut off then would otherwise be idle time).
#
# A lane runs a copy of this script (campaign-logs/lane_<x>.sh): bash reads a script as it goes,
# so editing or checking out this file must not change what a running lane executes next.
set -u
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1  # as the Makefile: SAC's learn holds 1 thread anyway
LOGS=campaign-logs

# A run's time, as the lanes schedule it: FIT_S + steps / RATE. Measured with two lanes running
# (results/*/*/status.json and curve.csv, 2026-12-14): 123-175 env steps/s of training per run,
# evaluations included (the slowest: transfer/door_damped-original-s0); a LASER fit and the env
# start took 420-550 s before the first step (offline, Door, 250k rows), other runs ~20 s.
# The second study: lane a runs at normal priority and lane b under `nice -n 19`, so lane a trains
# near the rate of a run alone (two lanes do 1.59x one: results/measurements/concurrency.md; at
# 149-163 env steps/s a lane for two, tools/bench_lanes.py, one alone would by that ratio be
# ~190-200, not yet measured on these tasks) and lane b gets
# what lane a leaves. So it was planned; measured, nice 19 changes little (below): each lane holds
# about a core, so the lanes' rates are measured, each on its own lane.
# Measured 2026-12-23 (curves' wall column, nothing else running): lane a 133 env steps/s on a Door
# expert (door-s2, 250k-270k) while lane b trained an online-LASER Door run at 89. So nice 19 buys
# lane a little: each lane holds about a core. A Wipe expert (1.5M, ~3.1 h at that rate) then fitted
# in no session there.
# The machine changes between sessions: measured again 2026-12-24 on an AMD EPYC machine (curve.csv's
# wall_s, 25k-step intervals 0-100k, both lanes on a Wipe expert, nothing else running): lane a 258
# (experts/wipe-s1), lane b 250 (wipe-s0). A Wipe expert then takes ~1.7 h and fits a session that
# starts it near its start. The rates below are those, rounded down; on a slower machine a run the
# FITTING pass takes may not fit after all, which only moves it to where `rest` puts it anyway (the
# Wipe experts lead the list). A LASER-space or online run trains slower than an original-space one
# (a decoder or a LASER update a step: 89 vs 133 above): for those runs these rates are optimistic.
# Since 2026-12-24 these are the fallback only: the FITTING cap plans with the rate measured now
# (lane_rate), since the rate also changes within a session (~290, then ~177 a run, at 10:45 that day).
RATE_A=240  # env steps/s of a run on lane a (normal priority): the measured 258, rounded down
RATE_B=240  # env steps/s of a run on lane b (nice 19): the measured 250, rounded down
RATE=$RATE_A  # the lane's own: set by lane_a / lane_b
FIT_S=600  # s before a run's first step, the longest measured rounded up

lane_rate() {  # env steps/s the FITTING cap plans with: the rate runs train at on this machine now
  # (`sweep status --rate`: the median last interval of the curves written in the last 30 min),
  # else, before any such curve (a new machine's first minutes), the lane's RATE
  local rate
  rate=$(.venv/bin/python -m laser_lib.sweep status results --rate 2>/dev/null)
  [ "${rate:-0}" -gt 0 ] 2>/dev/null && echo "$rate" || echo "$RATE"
}

until_s() {  # the session's end (epoch s) from campaign-logs/until while it lies ahead; else nothing
  local until
  until=$(cat "$LOGS/until" 2>/dev/null) && [ "$until" -gt "$(date +%s)" ] 2>/dev/null && echo "$until"
}

run_sweep() {  # profile $1, results root $2: params file $3's sweep (--only ... after it); with
  # FITTING set, its first run that finishes before until_s (one run a call: the cap is recomputed
  # from the time left before each, so runs that each fit alone are not run back to back past the end)
  # An end that passes during a FITTING pass caps the pass's remaining sweeps at 0 steps: uncapped,
  # they would run the rest's later runs before its first ones (2026-12-24: an end moved earlier by
  # hand had a pass start a 1.5M-step transfer run ahead of the Wipe experts); the next pass,
  # without FITTING, starts from the top.
  # A FITTING call runs one run, so the call repeats while it finishes one: a params file's fitting
  # runs all go before the next file's (2026-12-24: one candidate a pass let both lanes move on to
  # 1.5M-step transfer runs while 8 of issue 41's 100k candidates, which the claims wait for, waited).
  local cap=() until left=0 before
  if [ -z "${FITTING:-}" ]; then
    .venv/bin/python -m laser_lib.sweep "$3" --profile "$1" --results "$2" "${@:4}"
    return
  fi
  while :; do
    until=$(until_s) && left=$(( until - $(date +%s) - FIT_S ))  # s of training before the end
    cap=(--max-steps-left $(( left > 0 ? left * $(lane_rate) : 0 )))
    before=$(done_runs)
    .venv/bin/python -m laser_lib.sweep "$3" --profile "$1" --results "$2" "${@:4}" "${cap[@]}"
    [ "$(done_runs)" -gt "$before" ] || return 0
  done
}

sweep() { run_sweep study results "$@"; }  # one params file's study sweep

validate() {  # issue 38's validation runs of the online LASER's fix on task $1 (params/online.yaml,
  # profile validation, root results/validation: not the study's runs; descriptive)
  run_sweep validation results/validation params/online.yaml --only task="$1"
}

# The second study (issue 42) in the order its issue gives: the experts first (Door's, then Wipe's),
# and beside them what reads no LASER; Door's claims before Wipe's. Both lanes run the same list
# (run.lock shares its runs out: a run one lane is executing, the other leaves alone).
lane_a() { RATE=$RATE_A; settle b; }
lane_b() { RATE=$RATE_B; settle a; }  # started under nice -n 19 (`start`)

rest() {  # the study's runs that can run now, in order
  # the experts first: a Wipe expert (1.5M env steps, ~1.5-3.1 h a lane by the machine) finishes
  # within a session only if it starts near the session's start, and on a new machine a run cut off
  # starts again from 0; the shorter runs after them fill the sessions' ends (FITTING). Wipe's before
  # Door's (2026-12-24): Door's are trained, and on a new machine only their expert.npz is collected
  # again (~4 min a seed), which no run before the claims' LASER runs reads; first, it delayed
  # the Wipe experts' start by ~10 min of both lanes each session.
  sweep params/experts.yaml --only task=wipe
  sweep params/experts.yaml --only task=door
  # issue 38's validation of the online LASER (door 200k, wipe 300k a seed) before the baselines
  # that read no LASER: the issue closes on them and Exp3's online runs wait for it, while the
  # baselines' claims wait for their LASER runs (issue 41's choice) anyway
  validate door
  validate wipe
  sweep params/offline.yaml --only task=door --only variant=osc
  sweep params/transfer.yaml --only task=door_damped --only variant=original
  # each task's expert choice, once every seed of that task has finished (a sweep refuses a LASER
  # run while its task's choice is pending, or names another seed than its params file); a task
  # chosen before keeps its choice, and with nothing new to choose this evaluates nothing
  .venv/bin/python -m laser_lib.experts --results results --when-complete
  # a task at a time: a sweep refuses all its runs when one of them waits for its task's expert
  sweep params/laser_fits.yaml --only task=door
  sweep params/laser_space.yaml --only task=door
  sweep params/laser_fits.yaml --only task=wipe
  sweep params/laser_space.yaml --only task=wipe
  # The claims' LASER runs: a sweep refuses each until issue 41's choice (results/laser_space/
  # choice.json, from the candidates above) is made and written into its params file (latent_box_sds,
  # sac_warmup: laser_lib.sweep_checks.check_space_choice), so a lane that reaches one early skips it
  # in seconds. Door's claims before Wipe's (issue 42); Exp1's CDVAE, then Exp2's, then Exp3's.
  sweep params/offline.yaml --only task=door --only variant=CDVAE
  sweep params/transfer.yaml --only task=door_damped --only variant=CDVAE
  # the online LASER is a LASER variant too: its latent box follows issue 41's choice (latent_box_sds;
  # its warm-up acts in the original space, so sac_warmup has no counterpart there)
  sweep params/online.yaml --only task=door
  sweep params/offline.yaml --only task=wipe --only variant=osc
  sweep params/transfer.yaml --only task=wipe_circles --only variant=original
  sweep params/offline.yaml --only task=wipe --only variant=CDVAE
  sweep params/transfer.yaml --only task=wipe_circles --only variant=CDVAE
  sweep params/online.yaml --only task=wipe
  # Fig. 2's ablations (no claim in the text), then the KL weights (ours), then Exp4 (reads
  # offline/wipe-CDVAE-s0: refused until it is done)
  sweep params/offline.yaml --only variant=CDAE
  sweep params/offline.yaml --only variant=CVAE
  sweep params/offline.yaml --only variant=CAE
  sweep params/offline.yaml --only variant=DVAE
  sweep params/offline.yaml --only variant=DAE
  sweep params/offline.yaml --only variant=VAE
  sweep params/offline.yaml --only variant=AE
  sweep params/beta_kl.yaml
  sweep params/qualitative.yaml
}

lane_running() {  # is lane $1 of this checkout running? (its pid, as `start` wrote it, still that lane)
  local pid
  pid=$(cat "$LOGS/lane_$1.pid" 2>/dev/null) && [ -n "$pid" ] &&
    { tr '\0' ' ' < "/proc/$pid/cmdline"; } 2>/dev/null | grep -q "lane_$1.sh lane_$1"
}

done_run_dirs() {  # the run folders whose status.json says done, one a line (the study's and the
  # validation runs'; the first study's, results/literal/, is complete and committed)
  grep -ls '"done"' results/*/*/status.json results/validation/*/*/status.json 2>/dev/null | sed 's|/status.json$||'
}

done_runs() { done_run_dirs | wc -l; }

runs_executing() {  # is any run being executed now? (`sweep status`: its process is alive)
  .venv/bin/python -m laser_lib.sweep status results | awk '$3 == "running"' | grep -q .
}

settle() {  # `rest` until nothing is left that this lane can run
  # A pass can leave work behind: a run the other lane holds, or a sweep refused because a run it
  # reads (offline/wipe-CDVAE-s*) is still training there. So pass again while a pass finishes a
  # run; after an idle pass, look again every 10 min while the other lane ($1) is executing a run
  # (both lanes idle in here, each seeing the other alive, would otherwise wait for ever).
  # With a session end ahead (until_s), a pass first runs only what finishes before it (FITTING).
  local before
  while :; do
    before=$(done_runs)
    until_s >/dev/null && FITTING=1 rest
    [ "$(done_runs)" -gt "$before" ] && continue
    rest
    [ "$(done_runs)" -gt "$before" ] && continue
    lane_running "$1" && runs_executing || break
    echo "=== $(date -u +%FT%TZ) nothing to run here now; lane $1 is executing a run: again in ${SETTLE_WAIT_S:-600} s"
    sleep "${SETTLE_WAIT_S:-600}"
  done
}

finished_runs() {  # the done run folders with files git would add or commit (ignored ones aside)
  local d
  for d in $(done_run_dirs); do
    [ -n "$(git status --porcelain --untracked-files=all -- "$d")" ] && echo "$d"
  done
}

unexplained_large() {  # files of run folder $1 git would take above 2 MB that docs/large_files.md
  # gives no reason for (tests/test_notebooks.py fails on them; an expert's policy is ~3.5 MB)
  local f
  for f in $(git ls-files --others --modified --exclude-standard -- "$1"); do
    [ "$(stat -c %s "$f")" -gt 2000000 ] && ! grep -qF "| \`$f\` |" docs/large_files.md && echo "$f"
  done
}

curve_summary() {  # "100k env steps; return 138 at 0, 206 at the end" from run folder $1's curve.csv
  [ -f "$1/curve.csv" ] || { echo "no curve"; return; }
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
           { steps = $col["env_steps"]; ret = $col["return_mean"]; if (NR == 2) first = ret }
           END { printf "%gk env steps; return %.4g at 0, %.4g at the end", steps / 1000, first, ret }' "$1/curve.csv"
}

rebuild_report() {  # REPORT.md, tables and figures from a clone of HEAD, copied back; sets REBUILT
  # in a clone of HEAD, so nothing uncommitted enters the report
  local clean venv f
  clean=$(mktemp -d)
  git clone -q . "$clean"
  # `make figures` itself, run with this tree's .venv (-o: a clone's files are newer than its stamp,
  # which must not trigger a reinstall) and the clone's laser_lib (PYTHONPATH: .venv's editable
  # install points at this tree)
  venv="$PWD/.venv"
  (cd "$clean" && PYTHONPATH="$clean" make --no-print-directory -o "$venv/.installed" figures VENV="$venv") ||
    { rm -rf "$clean"; return 1; }
  REBUILT=$(cd "$clean" && git status --short --untracked-files=all results | awk '{print $2}')
  for f in $REBUILT; do mkdir -p "$(dirname "$f")"; cp "$clean/$f" "$f"; echo "rebuilt $f"; done
  rm -rf "$clean"
  .venv/bin/python tools/readme_results.py
}

commit_finished() {  # each finished run its own commit, then the report rebuilt and committed
  # Paths are named in each `git commit`, so nothing else staged in this checkout goes with them.
  # A report that fails to build stays pending (campaign-logs/report_pending) and is tried again.
  local d large committed=""
  for d in $(finished_runs); do
    large=$(unexplained_large "$d")
    if [ -n "$large" ]; then
      echo "$d: not committed: above 2 MB with no reason in docs/large_files.md: $large"
      continue
    fi
    git add -- "$d" && git commit -q -m "results: ${d#results/} ($(curve_summary "$d"))" -- "$d" &&
      committed="$committed ${d#results/}" && echo "committed $d"
  done
  [ -n "$committed" ] && echo "$committed" >> "$LOGS/report_pending"
  [ -s "$LOGS/report_pending" ] || return 0
  # the watcher's rebuilds at most every REPORT_EVERY_S s: each commits the figures anew (~0.8 MB
  # of palette PNGs), and ~150 rebuilds would outgrow issue 42's ~60 MB; `commit` by hand rebuilds now
  local last
  last=$(git log -1 --format=%ct --grep '^report: rebuilt' 2>/dev/null)
  if [ -n "${REPORT_EVERY_S:-}" ] && [ -n "$last" ] && [ $(( $(date +%s) - last )) -lt "$REPORT_EVERY_S" ]; then
    echo "report: pending ($(wc -w < "$LOGS/report_pending") run(s)); the last rebuild is under $REPORT_EVERY_S s old"
    return 0
  fi
  rebuild_report || { echo "report: make figures failed; pending"; return 1; }
  git add -- README.md $REBUILT || return 1
  if git diff --cached --quiet -- README.md $REBUILT; then
    echo "report: nothing changed"
  else
    git commit -q -m "report: rebuilt with$(tr '\n' ' ' < "$LOGS/report_pending" | tr -s ' ' | sed 's/ $//')" \
      -- README.md $REBUILT || return 1
    echo "committed the report"
  fi
  rm "$LOGS/report_pending"
}

case "${1:-}" in
  start)
    make --no-print-directory venv >/dev/null || exit 1  # a new machine: .venv from environment.txt first
    # a session's hard end can kill the watcher inside `git commit`, leaving git's index lock behind
    lock=$(git rev-parse --git-path index.lock)
    [ -e "$lock" ] && ! pgrep -x git >/dev/null && rm -f "$lock" && echo "removed a stale $lock"
    "$0" prune
    mkdir -p "$LOGS"
    if [ -n "${2:-}" ]; then  # the session's end: lanes that are already running read it too
      until=$(date -d "$2" +%s) || exit 1
      # a bare HH:MM already past today is the next day's (a session that ends after midnight)
      [[ "$2" =~ ^[0-9]{1,2}:[0-9]{2}$ ]] && [ "$until" -le "$(date +%s)" ] && until=$(date -d "tomorrow $2" +%s)
      [ "$until" -gt "$(date +%s)" ] || { echo "start $2: that time has passed" >&2; exit 1; }
      echo "$until" > "$LOGS/until" && echo "session end: $(date -d "@$until")"
    fi
    # lanes a and b, then the watcher (it commits each finished run): each a copy of this script
    # (a new file: see above), its pid in campaign-logs/lane_<x>.pid
    for lane in a b watch; do
      [ $lane = watch ] && log="$LOGS/watch.log" || log="$LOGS/lane_$lane.log"
      if lane_running $lane; then echo "lane $lane is already running"; continue; fi
      cp "$0" "$LOGS/.lane_$lane.sh" && mv "$LOGS/.lane_$lane.sh" "$LOGS/lane_$lane.sh"
      echo "=== start $(date -u +%FT%TZ) at $(git rev-parse --short HEAD)" >> "$log"
      # lane b at the lowest priority (see RATE_A above); its children (kernels, env workers) inherit it
      [ $lane = b ] && niceness=19 || niceness=0
      nohup nice -n $niceness bash "$LOGS/lane_$lane.sh" "lane_$lane" >> "$log" 2>&1 &
      echo $! > "$LOGS/lane_$lane.pid"
      echo "lane $lane: pid $!, log $log"
    done ;;
  lane_a) lane_a ;;
  lane_b) lane_b ;;
  lane_watch|watch)  # while a lane runs, and once more after both have ended
    # Near the session's end (from REPORT_FINAL_S before `start UNTIL` to an hour after it) the
    # report is rebuilt with every committed run: a session's hard end must not leave HEAD with
    # runs its committed report lacks (tests/test_analysis.py rebuilds that report from them)
    while lane_running a || lane_running b; do
      every=${REPORT_EVERY_S:-21600}
      until=$(cat "$LOGS/until" 2>/dev/null) && now=$(date +%s) &&
        [ "$now" -ge $(( until - ${REPORT_FINAL_S:-1800} )) ] 2>/dev/null && [ "$now" -le $(( until + 3600 )) ] && every=0
      echo "=== $(date -u +%FT%TZ)"; REPORT_EVERY_S=$every commit_finished; sleep "${WATCH_S:-300}"
    done
    echo "=== $(date -u +%FT%TZ) both lanes have ended"; commit_finished ;;
  commit) mkdir -p "$LOGS"; commit_finished ;;
  stop)
    # the lanes, their sweeps, and each sweep's kernel with its env workers (papermill starts a
    # kernel in a process group of its own, so the group is stopped, not only the kernel)
    # every sweep of a params file, whatever its profile (issue 38's validation runs are profile
    # `validation`: matching `--profile study` alone left lane b's sweep running, 2026-12-23)
    sweeps=$(pgrep -f "laser_lib.sweep params/")
    kernels=$(for s in $sweeps; do pgrep -P "$s" -f ipykernel_launcher; done)
    pkill -TERM -f "campaign.sh lane_[ab]|lane_[ab].sh lane_[ab]|lane_watch.sh lane_watch"
    for s in $sweeps; do kill -TERM "$s"; done
    for k in $kernels; do kill -TERM -- "-$k"; done
    sleep 5
    pgrep -af ipykernel_launcher && echo "kernels left (kill them: kill -- -PID)" || echo "stopped" ;;
  status)
    .venv/bin/python -m laser_lib.sweep status results --profile study | awk 'NR == 1 || $3 != "done"'
    for lane in a b; do
      lane_running $lane && state=running || state=stopped
      echo "lane $lane: $state (log $LOGS/lane_$lane.log)"
    done
    lane_running watch && echo "watcher: running (log $LOGS/watch.log)" || echo "watcher: stopped"
    until=$(until_s) && echo "session end: $(date -d "@$until") (runs that finish before it first)" ||
      echo "session end: none set (\`start UNTIL\`)" ;;
  finished)
    for d in $(finished_runs); do
      echo "$d"
      for f in $(unexplained_large "$d"); do
        echo "  $f: above 2 MB, not in docs/large_files.md: add its reason there before committing it"
      done
    done ;;
  prune)
    # A done run's checkpoints serve nothing (a run resumes from them only until it is done), and
    # once its small files are committed nothing of it is lost with them.
    freed=0
    for d in $(done_run_dirs); do
      [ -d "$d/checkpoints" ] || continue
      git ls-files --error-unmatch "$d/curve.csv" "$d/status.json" >/dev/null 2>&1 || continue
      kb=$(du -sk "$d/checkpoints" | cut -f1); rm -rf "$d/checkpoints"; freed=$((freed + kb))
      echo "pruned $d/checkpoints ($((kb / 1024)) MB)"
    done
    echo "freed $((freed / 1024)) MB" ;;
  report)
    rebuild_report || exit 1
    # staged: exactly the rebuilt files and the README (not the folders of runs still training)
    git add README.md $REBUILT && echo "staged; commit them" ;;
  *) sed -n '2,18p' "$0"; exit 2 ;;
esac
