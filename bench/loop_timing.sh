#!/usr/bin/env bash
# Loop timing: winchctl's real-time loop next to cyclictest (Debian rt-tests)
# at the same period, SCHED_FIFO priority and CPU, side by side in one run.
#
# What it measures: wake-up latency = (time the thread runs after
# clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) returns) - (the absolute
# deadline it slept to), in microseconds, one sample per 1 ms period.
#   * cyclictest: one thread, -p PRIO -a CPU -m -i 1000, absolute
#     clock_nanosleep (its default), --default-system (no /dev/cpu_dma_latency
#     tuning: winchctl does not do that either), -v -N: every sample in ns,
#     reduced here to p50/p99/max with the same percentile rule as winchctl
#     (sorted sample at index floor(q * (n - 1))).
#   * winchctl --sim --realtime --scenario hold --rate 1000: the firmware and
#     the simulated rig in one thread, paced by the same kind of sleep; it
#     writes wakeup_latency_us {p50, p99, max} and overruns to its metrics
#     JSON. Its samples cover the WHOLE run: boot, arming and pretension
#     (about 1.3 s), TRACKING (--duration; the hold scenario holds home) and
#     HOLDING (1 s), so a run is about duration + 2.3 s.
# Each round runs winchctl first, then cyclictest for the same number of
# periods as winchctl's whole run (its "samples", else its wall time), so both
# cover the same span of a noisy shared machine. The table prints each round,
# the median over the rounds and the median of the per-round p99 ratios
# winchctl / cyclictest; PASS / WARN against the issue's target (ratio <= 1.2)
# is printed, never enforced. "over" counts missed deadlines: a wake-up n
# periods late skips n deadlines, in both tools (winchctl's loops skip the
# deadlines that passed, as cyclictest does, rather than run them back to
# back), so a stall is one late sample in each and the tails compare.
#
# Exit status: 0 when every run produced its figures (whatever the ratio; a
# winchctl run that ends in FAULT, e.g. encoder_stale after a long stall of
# the machine, is reported in the table and still counts); 77 when SCHED_FIFO
# at the priority is not permitted (cyclictest cannot run: nothing measured);
# 2 for a bad option; 1 when a tool fails or winchctl does not run at the
# requested SCHED_FIFO priority and CPU (checked with chrt/taskset while it runs).
#
#   bench/loop_timing.sh [--rounds 3] [--duration 10] [--priority 80] [--cpu 1]
#                        [--out out/loop_timing] [--winchctl build/bin/winchctl]
#                        [--config config/paper.yaml]
# (--out and --config relative to the current directory; defaults under the repository)
set -euo pipefail

rounds=3
duration=10
prio=80
cpu=1
out="" # default: the repository's out/loop_timing
winchctl=""
config="" # default: the repository's config/paper.yaml
period_us=1000

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
need_arg() { [ $# -ge 2 ] || { echo "loop_timing: $1 needs a value" >&2; exit 2; }; }
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds) need_arg "$@"; rounds=$2; shift 2 ;;
    --duration) need_arg "$@"; duration=$2; shift 2 ;;
    --priority) need_arg "$@"; prio=$2; shift 2 ;;
    --cpu) need_arg "$@"; cpu=$2; shift 2 ;;
    --out) need_arg "$@"; out=$2; shift 2 ;;
    --winchctl) need_arg "$@"; winchctl=$2; shift 2 ;;
    --config) need_arg "$@"; config=$2; shift 2 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "loop_timing: unknown option $1 (--help)" >&2; exit 2 ;;
  esac
done
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "loop_timing: --rounds must be a positive integer" >&2; exit 2; }
[[ "$duration" =~ ^[0-9]+([.][0-9]+)?$ ]] && [[ ! "$duration" =~ ^0+([.]0+)?$ ]] ||
  { echo "loop_timing: --duration must be a positive number of seconds" >&2; exit 2; }
[[ "$prio" =~ ^[0-9]+$ ]] && [ "$prio" -ge 1 ] && [ "$prio" -le 99 ] ||
  { echo "loop_timing: --priority must be 1..99 (SCHED_FIFO)" >&2; exit 2; }
[[ "$cpu" =~ ^[0-9]+$ ]] || { echo "loop_timing: --cpu must be a CPU number" >&2; exit 2; }

# Paths given by the caller are relative to the caller's directory.
abspath() { case "$1" in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
[ -z "$out" ] || out=$(abspath "$out")
[ -z "$config" ] || config=$(abspath "$config")
[ -z "$winchctl" ] || winchctl=$(abspath "$winchctl")
cd "$(dirname "$0")/.."
repo=$PWD
[ -n "$config" ] || config=$repo/config/paper.yaml
[ -n "$out" ] || out=$repo/out/loop_timing

# --- tools ------------------------------------------------------------------
if ! command -v cyclictest >/dev/null 2>&1; then
  echo "== cyclictest not found: installing Debian's rt-tests (root or sudo)"
  # shellcheck source=../tools/deps.sh
  source tools/deps.sh
  # shellcheck disable=SC2034 # read by cdpr_install_deps
  CDPR_DEB_PACKAGES=(rt-tests) # only this one: the helper installs what is missing
  cdpr_install_deps || { echo "loop_timing: could not install rt-tests (apt-get install rt-tests)" >&2; exit 1; }
  command -v cyclictest >/dev/null 2>&1 || { echo "loop_timing: rt-tests installed but no cyclictest" >&2; exit 1; }
fi
if [ -z "$winchctl" ]; then
  winchctl=$repo/build/bin/winchctl
  if [ ! -x "$winchctl" ]; then
    echo "== $winchctl missing: building it (release preset)"
    source tools/deps.sh
    cdpr_install_deps
    cmake --preset release >/dev/null
    cmake --build --preset release --target winchctl
  fi
fi
[ -x "$winchctl" ] || { echo "loop_timing: no winchctl at $winchctl" >&2; exit 1; }
python=$(command -v python3) || { echo "loop_timing: python3 is needed for the statistics" >&2; exit 1; }

# --- permissions and CPUs -----------------------------------------------------
if ! chrt -f "$prio" true 2>/dev/null; then
  echo "loop_timing: SCHED_FIFO priority $prio is not permitted here (run as root, or raise RLIMIT_RTPRIO," >&2
  echo "  e.g. '@realtime - rtprio 99' in /etc/security/limits.d/): cyclictest cannot run, nothing measured" >&2
  exit 77
fi
allowed=$("$python" -c 'import os; print(" ".join(map(str, sorted(os.sched_getaffinity(0)))))')
if [[ " $allowed " != *" $cpu "* ]]; then
  new=${allowed##* }
  echo "loop_timing: note: CPU $cpu is not available here (CPUs: $allowed); using CPU $new"
  cpu=$new
fi
main_cpu="" # cyclictest's main thread (it only reads the samples) off the measured CPU
for c in $allowed; do if [ "$c" != "$cpu" ]; then main_cpu=$c; break; fi; done

mkdir -p "$out"
echo "== loop timing: period $period_us us, SCHED_FIFO $prio, CPU $cpu, $rounds round(s);" \
  "winchctl --duration $duration s; raw files in $out"

# --- rounds -------------------------------------------------------------------
for r in $(seq 1 "$rounds"); do
  wj=$out/round${r}_winchctl.json
  rm -f "$wj"
  echo "-- round $r/$rounds: winchctl --sim --realtime --scenario hold"
  t0=$(date +%s%N)
  "$winchctl" --config "$config" --sim --realtime --scenario hold --rate $((1000000 / period_us)) \
    --duration "$duration" --rt-priority "$prio" --cpu "$cpu" --metrics "$wj" >"$out/round${r}_winchctl.log" 2>&1 &
  pid=$!
  # Check that the loop really runs as asked (the comparison means nothing otherwise).
  sleep 0.5
  policy=$(chrt -p "$pid" 2>/dev/null | tr '\n' ' ' || true)
  affinity=$(taskset -cp "$pid" 2>/dev/null || true)
  set +e
  wait "$pid"
  rc=$?
  set -e
  t1=$(date +%s%N)
  if [ -n "$policy" ] && { [[ "$policy" != *"SCHED_FIFO"* ]] || [[ "$policy" != *"priority: $prio "* ]] ||
                           [[ "$affinity" != *": $cpu" ]]; }; then
    echo "loop_timing: winchctl did not run as requested (SCHED_FIFO $prio on CPU $cpu): $policy/ $affinity" >&2
    echo "  (--rt-priority/--cpu are applied in the --sim --realtime path by apply_realtime in winchctl_main.cpp)" >&2
    exit 1
  fi
  # 0: STOPPED; 1: the run ended in another state (reported); else: the tool failed.
  if { [ $rc -ne 0 ] && [ $rc -ne 1 ]; } || [ ! -s "$wj" ]; then
    echo "loop_timing: winchctl failed (exit $rc); its output:" >&2
    cat "$out/round${r}_winchctl.log" >&2
    exit 1
  fi
  grep -i 'warning' "$out/round${r}_winchctl.log" || true
  # As many periods as winchctl's run: its sample count where the JSON has it, else its wall time.
  loops=$("$python" -c 'import json, sys; print(json.load(open(sys.argv[1]))["wakeup_latency_us"].get("samples", 0))' "$wj")
  [ "$loops" -gt 0 ] || loops=$(( (t1 - t0) / (period_us * 1000) ))
  [ "$loops" -ge 100 ] || loops=100
  echo "-- round $r/$rounds: cyclictest, $loops periods (winchctl's whole run)"
  ct=(cyclictest -t 1 -p "$prio" -a "$cpu" -m -i "$period_us" -l "$loops" -q -v -N --default-system)
  [ -z "$main_cpu" ] || ct+=(--mainaffinity="$main_cpu")
  if ! "${ct[@]}" >"$out/round${r}_cyclictest.txt" 2>"$out/round${r}_cyclictest.err"; then
    echo "loop_timing: cyclictest failed: ${ct[*]}" >&2
    cat "$out/round${r}_cyclictest.err" >&2
    exit 1
  fi
done

# --- table --------------------------------------------------------------------
"$python" - "$out" "$rounds" "$period_us" "$prio" "$cpu" "$duration" <<'EOF' | tee "$out/summary.txt"
import json, re, statistics, sys

out, rounds, period_us, prio, cpu, duration = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5], sys.argv[6]
sample = re.compile(r"^\s*0:\s*\d+:\s*(-?\d+)\s*$")

def pct(sorted_v, q):  # winchctl's rule (sim/metrics.cpp percentile)
    return sorted_v[int(q * (len(sorted_v) - 1))]

rows = []
for r in range(1, rounds + 1):
    with open(f"{out}/round{r}_cyclictest.txt") as f:
        v = sorted(int(m.group(1)) / 1000.0 for m in map(sample.match, f) if m)
    if not v:
        sys.exit(f"loop_timing: no samples in {out}/round{r}_cyclictest.txt")
    ct = dict(p50=pct(v, 0.5), p99=pct(v, 0.99), max=v[-1], over=sum(int(x // period_us) for x in v), n=len(v))
    with open(f"{out}/round{r}_winchctl.json") as f:
        j = json.load(f)
    w = j["wakeup_latency_us"]
    wc = dict(p50=w["p50"], p99=w["p99"], max=w["max"], over=j["overruns"],
              state=j.get("final_state", "?") + ("" if j.get("fault", "none") == "none" else " " + j["fault"]))
    rows.append((r, ct, wc, wc["p99"] / ct["p99"] if ct["p99"] > 0 else float("inf")))

med = lambda xs: statistics.median(xs)
print()
print(f"wake-up latency, us (actual wake - absolute deadline), period {period_us} us, SCHED_FIFO {prio}, CPU {cpu}")
print(f"winchctl: whole run (boot + arming + pretension ~1.3 s, hold {duration} s, HOLDING 1 s);"
      " cyclictest: the same number of periods")
hdr = f"{'round':<7}| {'cyclictest p50':>14} {'p99':>8} {'max':>9} {'over':>5} | {'winchctl p50':>12} {'p99':>8} {'max':>9} {'over':>5} {'final state':<22}| {'p99 ratio':>9}"
print(hdr)
print("-" * len(hdr))
for r, ct, wc, ratio in rows:
    print(f"{r:<7}| {ct['p50']:>14.1f} {ct['p99']:>8.1f} {ct['max']:>9.1f} {ct['over']:>5d} |"
          f" {wc['p50']:>12.1f} {wc['p99']:>8.1f} {wc['max']:>9.1f} {wc['over']:>5d} {wc['state']:<22}| {ratio:>9.2f}")
print("-" * len(hdr))
mc = {k: med([row[1][k] for row in rows]) for k in ("p50", "p99", "max", "over")}
mw = {k: med([row[2][k] for row in rows]) for k in ("p50", "p99", "max", "over")}
mratio = med([row[3] for row in rows])
print(f"{'median':<7}| {mc['p50']:>14.1f} {mc['p99']:>8.1f} {mc['max']:>9.1f} {mc['over']:>5g} |"
      f" {mw['p50']:>12.1f} {mw['p99']:>8.1f} {mw['max']:>9.1f} {mw['over']:>5g} {'':<22}| {mratio:>9.2f}")
print()
verdict = "PASS" if mratio <= 1.2 else "WARN"
print(f"p99 ratio winchctl / cyclictest, median over {rounds} round(s): {mratio:.2f} -> {verdict} (target <= 1.2; printed, not enforced)")
print(f"ratio of the median p99s: {mw['p99'] / mc['p99'] if mc['p99'] > 0 else float('inf'):.2f}"
      f"; of the median p50s: {mw['p50'] / mc['p50'] if mc['p50'] > 0 else float('inf'):.2f}")
EOF
