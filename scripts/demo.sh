#!/usr/bin/env bash
# The main job on the shipped demo model: set-up, Release build, then the job.
# Outputs go to ./out/demo (printed at the end).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/setup.sh"
FRESA_TARGET=fresa bash "$root/scripts/build.sh"
fresa="$root/build/app/fresa"
model="$root/resources/demo/figurine.stl"
out="$root/out/demo"
mkdir -p "$out"

"$fresa" info "$model" | tee "$out/info.txt"
xvfb-run -a -s "-screen 0 1600x1000x24" "$fresa" gui --open "$model" --screenshot "$out/figurine.png"
# The 4-axis plan so far: prefilter, saliency, rotation axis, visibility (seed appendix A).
"$fresa" plan "$model" -o "$out/plan"
# The whole job from that plan: every setup's roughing and finishing, one UCCNC program per
# setup for the Stepcraft 2840, the setup sheet and job.json.
"$fresa" job "$out/plan" --model "$model" -o "$out/job"
# Proof before the machine runs it: every program simulated on one stock and compared with
# the model (0.1 mm cells here to keep the demo short; the default is 0.05 mm). Exit 3 means
# the job does not meet the tolerance: the report says where and why.
status=0
"$fresa" verify "$out/job" --resolution 0.1 || status=$?
if [ "$status" -ne 0 ] && [ "$status" -ne 3 ]; then exit "$status"; fi

echo
echo "Outputs:"
echo "  check report: $out/info.txt"
echo "  rendering:    $out/figurine.png"
echo "  plan:         $out/plan/report.html (plan.json, segmentation.ply, timings.json beside it)"
echo "  job:          $out/job/setup-sheet.html, $out/job/job.json, $out/job/NN-<setup>.tap"
echo "  verification: $out/job/verify/report.html (verify.json, simulated.stl, deviation.ply beside it)"
