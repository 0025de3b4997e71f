#!/usr/bin/env bash
# A scene (the demo when SCENE is not given) at 160x120 in validation mode through
# the reference ray caster, Blender (Cycles) and POV-Ray; each production renderer
# must reach MIN_PSNR dB against the reference. With MODE "lit" the scene renders
# as it is written instead (lit surfaces, shadows), not in validation mode.
# Images, diff images and report.json stay in OUTDIR.
# Usage: validation.sh FLOWSCENE OUTDIR PYTHON MIN_PSNR [SCENE [MODE]]
set -eu
flowscene=$1
out=$2
python=$3
min_psnr=$4
scene=${5:-}
mode=--validation
[ "${6:-}" = lit ] && mode=
rm -rf "$out"
if [ -n "$scene" ]; then
  "$flowscene" render "$scene" $mode --size 160x120 --out "$out" >/dev/null
else
  "$flowscene" demo $mode --size 160x120 --out "$out" >/dev/null
fi
"$python" - "$out/report.json" "$min_psnr" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
threshold = float(sys.argv[2])
failed = False
for backend in ("blender", "povray"):
    r = report["renderers"][backend]
    if "error" in r:
        print(f"FAIL {backend}: {r['error']}")
        failed = True
        continue
    psnr = r["psnr_vs_reference"]
    verdict = "ok" if psnr >= threshold else "FAIL"
    failed |= psnr < threshold
    print(f"{verdict} {backend}: PSNR {psnr:.2f} dB against the reference (threshold {threshold} dB), "
          f"rmse {r['rmse_vs_reference']:.4f}, differing pixels {100 * r['differing_fraction_vs_reference']:.1f}%, "
          f"{r['seconds']:.1f} s")
print(f"reference: {report['renderers']['reference']['seconds']:.2f} s; images in {sys.argv[1].rsplit('/', 1)[0]}")
sys.exit(1 if failed else 0)
PY
