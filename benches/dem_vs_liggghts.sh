#!/usr/bin/env bash
# Particle-steps per second of the built-in DEM beside LIGGGHTS on the demo plough scene
# (src/dem/demo_scene.toml), both from the same pour, on this machine in this run: 1 thread /
# 1 rank and 2 threads / 2 ranks, settling and ploughing apart. Prints grains, steps, seconds
# and particle-steps/s per run, then medians over REPEATS runs and the ratios; also per
# CPU-second of the whole run (user + system time of all threads or ranks, from /usr/bin/time:
# steadier than wall time on a shared machine, but blind to what a second core adds).
#   REPEATS=3 benches/dem_vs_liggghts.sh
# SCENE=paper (or a scene file) runs another scene; SETTLE_TIME and TRAVEL, when set, shorten
# its settling and ploughing for both engines alike (e.g. SCENE=paper SETTLE_TIME=3 TRAVEL=10);
# BIN=FILE benches that espm-post binary instead of building this checkout's.
# BED=DIR ploughs a settled bed instead of settling every run: the scene's bed from the
# espm bed cache DIR (settled there once, by the first run, when missing), the same grains
# written for LIGGGHTS as a data file; only the ploughing stage is timed then.
# Needs `liggghts` and `mpirun` (Open MPI); the machine may be shared: repeat, read medians.
set -euo pipefail
cd "$(dirname "$0")/.."
REPEATS=${REPEATS:-3}
if [ -z "${BIN:-}" ]; then
  cargo build --release --quiet
  BIN=${CARGO_TARGET_DIR:-target}/release/espm-post
fi
command -v liggghts >/dev/null || { echo "liggghts not found (apt-get install -y liggghts)"; exit 1; }
WORK=$(mktemp -d /tmp/dem_vs_liggghts.XXXXXX)
trap 'rm -rf "$WORK"' EXIT

# the scene (the demo unless SCENE says), settling every run (no cached bed) unless BED says
SCENE=${SCENE:-demo}
if [ -f "$SCENE" ]; then cp "$SCENE" "$WORK/base.toml"; else "$BIN" scene "$SCENE" >"$WORK/base.toml"; fi
CACHE=off
[ -n "${BED:-}" ] && CACHE=$(mkdir -p "$BED" && cd "$BED" && pwd)
sed -e "s|^\[dem\]|[dem]\nbed_cache = \"$CACHE\"|" \
  -e "${SETTLE_TIME:+s/^settle_time *=.*/settle_time = $SETTLE_TIME/}" \
  -e "${TRAVEL:+s/^travel *=.*/travel = $TRAVEL/}" \
  -e "${TRAVEL:+s/^window *=.*/window = [0.0, $TRAVEL]/}" "$WORK/base.toml" >"$WORK/scene.toml"
echo "scene $SCENE${SETTLE_TIME:+, settle_time $SETTLE_TIME}${TRAVEL:+, travel $TRAVEL}${BED:+, settled bed from $BED}" >&2
"$BIN" simulate "$WORK/scene.toml" -o "$WORK/unused" --pour-data "$WORK/pour.data" >/dev/null
STAGES="settling ploughing"
if [ -n "${BED:-}" ]; then
  STAGES=ploughing
  # the bed file: settled and stored by a first short run when the cache lacks it
  sed -e 's/^travel *=.*/travel = 0.001/' -e 's/^window *=.*/window = [0.0, 0.001]/' \
    "$WORK/scene.toml" >"$WORK/prep.toml"
  for _ in 1 2; do
    BEDFILE=$("$BIN" simulate "$WORK/prep.toml" -o "$WORK/unused" | sed -n 's/^settling: *skipped, bed from //p')
    [ -n "$BEDFILE" ] && break
  done
  # its grains (id type radius x y vx vy) as the LIGGGHTS data file, types as in the pour's
  awk -v types="$(awk '$2 == "atom" && $3 == "types" { print $1 }' "$WORK/pour.data")" \
    -v L="$(sed -n 's/^# length //p' "$BEDFILE")" -v rho="$(sed -n 's/^density *= *\([^ #]*\).*/\1/p' "$WORK/scene.toml")" '
    !/^#/ { n++; a[n] = $1 " " $2 " " 2 * $3 " " rho " " $4 " " $5 " 0"; v[n] = $1 " " $6 " " $7 " 0 0 0 0"
            if ($5 + $3 > top) top = $5 + $3 }
    END { printf "espm settled bed\n\n%d atoms\n%d atom types\n\n0 %s xlo xhi\n0 %s ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms\n\n", n, types, L, top
          for (i = 1; i <= n; i++) print a[i]; printf "\nVelocities\n\n"; for (i = 1; i <= n; i++) print v[i] }' \
    "$BEDFILE" >"$WORK/pour.data"
  echo "bed $BEDFILE" >&2
fi
val() { sed -n "s/^$1 *= *\([^ #]*\).*/\1/p" "$WORK/scene.toml" | head -1; }
DT=$(val dt); KN=$(val kn); KT=$(val kt); EN=$(val restitution); MU=$(val friction)
RHO=$(val density); VC=$(val speed); ALPHA=$(val angle_deg); DEPTH=$(val depth)
SETTLE=$(val settle_time); TRAVEL=$(val travel)
NSETTLE=$(awk -v t="$SETTLE" -v dt="$DT" 'BEGIN{printf "%d", t/dt + 0.5}')
[ -n "${BED:-}" ] && NSETTLE=0
NPLOUGH=$(awk -v s="$TRAVEL" -v v="$VC" -v dt="$DT" 'BEGIN{printf "%d", s/(v*dt) + 0.5}')

RESULTS="$WORK/results"
CPU="$WORK/cpu_results"
: >"$RESULTS"
: >"$CPU"
# ours: "settling:  grains N, steps S, wall T s, P particle-steps/s"
run_ours() {
  local threads=$1 out="$WORK/ours$1"
  rm -rf "$out"
  busy_mark
  /usr/bin/time -f "%U %S" -o "$WORK/cpu" \
    "$BIN" simulate "$WORK/scene.toml" -o "$out" --threads "$threads" >"$WORK/ours.log"
  for stage in $STAGES; do
    awk -v st="$stage" -v th="$threads" '$1 == st":" {
      gsub(",", ""); printf "builtin %s %s %s %s %s\n", th, st, $3, $5, $7 }' "$WORK/ours.log" >>"$RESULTS"
  done
  cpu_line builtin "$threads" "$(awk '$1 == "total:" { gsub(",", ""); print $3, $5 }' "$WORK/ours.log")"
  # the tip for the LIGGGHTS deck: the lowest plough disc of the first frame
  awk 'NR > 9 && $2 == 2 { if (y == "" || $4 < y) { x = $3; y = $4 } } END { print x, y }' \
    "$out/dump.0.txt" >"$WORK/tip"
}
# LIGGGHTS: "Loop time of T on P procs for S steps with N atoms"
run_liggghts() {
  local ranks=$1 tip
  read -r -a tip <"$WORK/tip"
  busy_mark
  (cd "$WORK" && /usr/bin/time -f "%U %S" -o "$WORK/cpu" mpirun --allow-run-as-root -np "$ranks" liggghts -in "$OLDPWD/liggghts_inputs/bench_plough.in" \
    -var data pour.data -var L "$(val bed_length)" -var dt "$DT" -var kn "$KN" -var kt "$KT" \
    -var en "$EN" -var mu "$MU" -var rho "$RHO" -var vc "$VC" -var alpha "$ALPHA" \
    -var nsettle "$NSETTLE" -var nplough "$NPLOUGH" -var tipx "${tip[0]}" -var tipy "${tip[1]}" \
    -var bladeh "$(awk -v h="$DEPTH" 'BEGIN{print 2*h}')" -var thermo 100000 \
    -log "$WORK/log.liggghts" >/dev/null)
  awk -v r="$ranks" -v stages="$STAGES" '/^Loop time of/ { n++; st = (n == 1) ? "settling" : "ploughing"
      if (index(stages, st)) printf "liggghts %s %s %s %s %s\n", r, st, $12, $9, $4 }' "$WORK/log.liggghts" >>"$RESULTS"
  # grains × all steps (the plough stage's atom count, as for ours)
  cpu_line liggghts "$ranks" "$(awk '/^Loop time of/ { s += $9; n = $12 } END { print n, s }' "$WORK/log.liggghts")"
}
# "ENGINE CORES total GRAINS STEPS CPU_SECONDS OTHERS" from /usr/bin/time's "user system";
# OTHERS: the CPU seconds the rest of the machine used meanwhile (/proc/stat's busy time
# since busy_mark, less the run's own): a run that others disturbed shows there
cpu_line() {
  local own others
  own=$(awk '{ print $1 + $2 }' "$WORK/cpu")
  others=$(awk -v own="$own" -v mark="$MARK" -v hz="$(getconf CLK_TCK)" \
    '$1 == "cpu" { printf "%.1f", ($2 + $3 + $4 + $7 + $8 + $9 - mark) / hz - own }' /proc/stat)
  echo "$1 $2 $3 $own $others" >>"$CPU"
}
busy_mark() { MARK=$(awk '$1 == "cpu" { print $2 + $3 + $4 + $7 + $8 + $9 }' /proc/stat); }

for rep in $(seq "$REPEATS"); do
  for n in 1 2; do
    run_ours "$n"
    run_liggghts "$n"
  done
  echo "run $rep of $REPEATS done" >&2
done

echo "engine   cores stage      grains  steps   seconds  particle-steps/s"
awk '{ printf "%-8s %5s %-10s %6s %7s %9.2f  %.3e\n", $1, $2, $3, $4, $5, $6, $4 * $5 / $6 }' "$RESULTS"
echo
echo "medians over $REPEATS runs:"
awk 'function median(list,   v, n, i, j, t) {
    n = split(list, v, " ")
    for (i = 2; i <= n; i++) for (j = i; j > 1 && v[j - 1] + 0 > v[j] + 0; j--) { t = v[j]; v[j] = v[j - 1]; v[j - 1] = t }
    return (n % 2) ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
  }
  { k = $1 " " $2 " " $3; r[k] = r[k] " " ($4 * $5 / $6); g[k] = $4 }
  END {
    for (k in r) {
      m = median(r[k]); med[k] = m; printf "  %-24s grains %6s  %.3e particle-steps/s\n", k, g[k], m
    }
    for (st = 1; st <= 2; st++) {
      s = (st == 1) ? "settling" : "ploughing"
      if (!(("builtin 1 " s) in med)) continue
      printf "%s: builtin/LIGGGHTS 1 core %.2f, 2 cores %.2f; second core: builtin %.2f, LIGGGHTS %.2f\n", s,
        med["builtin 1 " s] / med["liggghts 1 " s], med["builtin 2 " s] / med["liggghts 2 " s],
        med["builtin 2 " s] / med["builtin 1 " s], med["liggghts 2 " s] / med["liggghts 1 " s]
    }
  }' "$RESULTS"

echo
echo "per CPU-second of the whole run (pour or read, settling, ploughing, dumps; others: the"
echo "CPU seconds the rest of the machine used during the run):"
awk '{ printf "%-8s %5s total      %6s %7s %9.2f  %.3e  others %s\n", $1, $2, $3, $4, $5, $3 * $4 / $5, $6 }' "$CPU"
awk 'function median(list,   v, n, i, j, t) {
    n = split(list, v, " ")
    for (i = 2; i <= n; i++) for (j = i; j > 1 && v[j - 1] + 0 > v[j] + 0; j--) { t = v[j]; v[j] = v[j - 1]; v[j - 1] = t }
    return (n % 2) ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
  }
  { k = $1 " " $2; r[k] = r[k] " " ($3 * $4 / $5) }
  END {
    for (c = 1; c <= 2; c++)
      printf "medians, %d core(s): builtin %.3e, LIGGGHTS %.3e particle-steps per CPU-second: ratio %.2f\n", c,
        median(r["builtin " c]), median(r["liggghts " c]), median(r["builtin " c]) / median(r["liggghts " c])
  }' "$CPU"
