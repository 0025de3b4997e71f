#!/usr/bin/env bash
# cli.df3_bits: POV-Ray's df3 files in 8, 16 and 32 bits ([render] df3_bits). The
# files hold the same values to within half a step of the coarser depth, their
# sizes are 6 + bytes * samples, and POV-Ray renders each to within 45 dB of the
# reference in validation mode.
# Usage: df3_bits.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work"
mkdir -p "$work"
for bits in 8 16 32; do
  cat > "$work/v$bits.toml" <<TOML
name = "df3_$bits"
field = "builtin:tornado?res=32"
[[looks]]
type = "scalar_volume"
quantity = "vorticity_magnitude"
voxel_size = 0.03125
colormap = "magma"
opacity = [[0.0, 0.0], [0.1, 0.0], [1.0, 1.0]]
[camera]
position = [1.9, -1.5, 1.25]
look_at = [0.5, 0.5, 0.45]
[render]
df3_bits = $bits
TOML
  "$flowscene" render "$work/v$bits.toml" --validation --size 96x72 --out "$work/out$bits" --backends reference,povray >/dev/null
done
"$python" - "$work" <<'PY'
import json, struct, sys
work = sys.argv[1]
values = {}
for bits in (8, 16, 32):
    data = open(f"{work}/out{bits}/povray/vorticity_magnitude.df3", "rb").read()
    nx, ny, nz = struct.unpack(">3H", data[:6])
    n = nx * ny * nz
    width = bits // 8
    assert len(data) == 6 + width * n, f"{bits} bits: {len(data)} bytes for {n} samples"
    code = {1: "B", 2: "H", 4: "I"}[width]
    full = float(2 ** bits - 1)
    values[bits] = [v / full for v in struct.unpack(f">{n}{code}", data[6:])]
    psnr = json.load(open(f"{work}/out{bits}/report.json"))["renderers"]["povray"]["psnr_vs_reference"]
    print(f"{bits} bits: {len(data)} bytes, POV-Ray {psnr:.2f} dB against the reference")
    assert psnr >= 45, f"{bits} bits: {psnr} dB"
for bits, step in ((8, 1 / 255), (16, 1 / 65535)):
    worst = max(abs(a - b) for a, b in zip(values[bits], values[32]))
    print(f"{bits} bits against 32: max difference {worst:.3g} (half a step: {step / 2:.3g})")
    assert worst <= step / 2 + 1e-9, f"{bits} bits differ from 32 by {worst}"
print("df3 depths agree")
PY
