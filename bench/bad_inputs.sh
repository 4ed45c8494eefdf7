#!/usr/bin/env bash
# Every class of bad input tried against a fresh affordd through the real CLIs, printed as a
# Markdown table: input, exit code (0 taken, 1 refused by the server, 2 refused by the CLI) and
# the first line of the answer. The table in docs/security.md is this script's output; the
# integration tests assert the same answers.
# Usage: bench/bad_inputs.sh > table.md   (needs ./build)
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/start_affordd.sh
start_affordd --no-demo-models --max-faces 1000
CTL=(./build/client/affordctl --server "$ADDR")
D="$WORK/inputs"
mkdir -p "$D"
AFF=(./build/client/afford --server "$ADDR")
INTR=(--fx 525 --fy 525 --cx 319.5 --cy 239.5)

row() {  # row DESCRIPTION COMMAND...: one table row with the answer of COMMAND
  local what="$1"
  shift
  local out rc
  set +e
  "$@" >"$WORK/row.out" 2>"$WORK/row.err"
  rc=$?
  set -e
  # The tool's own line (a library may print before it).
  out="$(grep -E '^(afford|affordctl): ' "$WORK/row.err" | head -1 || true)"
  out="${out#afford: }"
  out="${out#affordctl: }"
  if [[ -z "$out" ]]; then out="$(grep -v '^$' "$WORK/row.err" | head -1 || true)"; fi
  if [[ -z "$out" ]]; then out="$(grep -v '^$' "$WORK/row.out" | head -1 || true)"; fi
  out="${out//|/\\|}"
  out="${out//$WORK\/inputs\//}"
  printf '| %s | %s | %s |\n' "$what" "$rc" "$out"
}

tetra='v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\n'
mesh() {  # mesh NAME CONTENT (printf format)
  printf "$2" >"$D/$1"
  echo "$D/$1"
}
python3 - "$D" <<'EOF'
import struct, sys, zlib
d = sys.argv[1]
def chunk(t, b):
    return struct.pack('>I', len(b)) + t + b + struct.pack('>I', zlib.crc32(t + b) & 0xffffffff)
def png(name, w, h, payload):
    ihdr = struct.pack('>IIBBBBB', w, h, 16, 0, 0, 0, 0)
    open(f'{d}/{name}', 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', ihdr) +
                                     chunk(b'IDAT', zlib.compress(payload, 9)) + chunk(b'IEND', b''))
png('bomb.png', 8000, 8000, b'\0' * (8000 * 16001))            # 128 MB of zeros in 120 KB
png('huge_header.png', 60000, 60000, b'\0' * 1024)
png('truncated.png', 640, 480, b'\0' * 1000)
row = b'\0' + struct.pack('>H', 1000) * 640                     # a wall 1 m away
png('good.png', 640, 480, row * 480)
open(f'{d}/deep.gltf', 'w').write('{"asset":{"version":"2.0"},"a":' + '[' * 200000 + ']' * 200000 + '}')
open(f'{d}/external.gltf', 'w').write('{"asset":{"version":"2.0"},"buffers":[{"uri":"mesh.bin","byteLength":36}],'
    '"bufferViews":[{"buffer":0,"byteLength":36}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,'
    '"type":"VEC3","max":[1,1,0],"min":[0,0,0]}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],'
    '"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}')
open(f'{d}/liar.ply', 'w').write('ply\nformat binary_little_endian 1.0\nelement vertex 100000000\n'
    'property float x\nproperty float y\nproperty float z\nelement face 1\n'
    'property list uchar int vertex_indices\nend_header\n')
# 400 separate tetrahedra in a row (a mesh of many components), and 2000 triangles.
tet = lambda i: (f'v {i/10} 0 0\nv {i/10+0.05} 0 0\nv {i/10} 0.05 0\nv {i/10} 0 0.05\n'
                 f'f {4*i+1} {4*i+3} {4*i+2}\nf {4*i+1} {4*i+2} {4*i+4}\n'
                 f'f {4*i+1} {4*i+4} {4*i+3}\nf {4*i+2} {4*i+3} {4*i+4}\n')
open(f'{d}/many_parts.obj', 'w').write(''.join(tet(i) for i in range(200)))
tri = ''.join(f'v {i} 0 0\nv {i}.5 0 0\nv {i} 0.5 0\nf {3*i+1} {3*i+2} {3*i+3}\n' for i in range(2000))
open(f'{d}/many_faces.obj', 'w').write(tri)
EOF
open_box='v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nv 0 0 0.1\nv 0.1 0 0.1\nv 0.1 0.1 0.1\nv 0 0.1 0.1\nf 1 2 3\nf 1 3 4\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n'
# A 40 x 640 frame: intrinsics for 640 x 480 do not fit it.
head -c 51200 /dev/zero >"$D/small.raw"

echo "| input | exit | answer |"
echo "|---|---|---|"
echo "| **meshes** (\`affordctl model add\`) | | |"
row "a good tetrahedron (for the rows below)" "${CTL[@]}" model add "$(mesh ok.obj "${tetra}f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")"
row "empty file" "${CTL[@]}" model add "$(mesh empty.obj '')"
row "not a mesh (text with a mesh extension)" "${CTL[@]}" model add "$(mesh notes.obj 'hello\nworld\n')"
row "unknown format" "${CTL[@]}" model add "$(mesh notes.xyz '1 2 3\n')"
row "NaN coordinate" "${CTL[@]}" model add "$(mesh nan.obj 'v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n')"
row "infinite coordinate" "${CTL[@]}" model add "$(mesh inf.obj 'v 0 0 0\nv 1 0 0\nv inf 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n')"
row "face index out of range (OBJ)" "${CTL[@]}" model add "$(mesh index.obj "${tetra}f 1 2 9\n")"
row "face index out of range (OFF)" "${CTL[@]}" model add "$(mesh index.off 'OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 9\n')"
row "only zero-area faces" "${CTL[@]}" model add "$(mesh line.obj 'v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n')"
row "flat (all in one plane)" "${CTL[@]}" model add "$(mesh flat.obj 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n')"
row "only lines and points" "${CTL[@]}" model add "$(mesh lines.obj "${tetra}l 1 2\np 3\n")"
row "lines among faces (kept faces, dropped lines)" "${CTL[@]}" model add "$(mesh some_lines.obj "${tetra}f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nl 1 2\nf 1 2\n")"
row "open (a box without its lid): registered, a warning follows" "${CTL[@]}" model add "$(mesh open_box.obj "$open_box")"
row "inside out (every face reversed): registered" "${CTL[@]}" model add "$(mesh inverted.obj "${tetra}f 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n")"
row "non-manifold (three faces on one edge): registered" "${CTL[@]}" model add "$(mesh fin.obj "${tetra}v 0.05 -0.1 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nf 1 2 5\n")"
row "200 separate tetrahedra in a row, 20 m long (many components)" "${CTL[@]}" model add "$D/many_parts.obj"
row "millimetres sent as metres (a 900 m object)" "${CTL[@]}" model add "$(mesh huge.obj 'v 0 0 0\nv 900 0 0\nv 0 900 0\nv 0 0 900\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n')"
row "metres sent as millimetres (a 0.1 mm object)" "${CTL[@]}" model add "$(mesh tiny.obj "${tetra}f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")" --units mm
row "PLY header claiming 100 million vertices (281 bytes)" "${CTL[@]}" model add "$D/liar.ply"
row "PLY with fewer vertices than its header says" "${CTL[@]}" model add "$(mesh short.ply 'ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n')"
row "glTF JSON nested 200,000 deep" "${CTL[@]}" model add "$D/deep.gltf"
row "glTF with an external buffer" "${CTL[@]}" model add "$D/external.gltf"
row "more faces than --max-faces (1000 here)" "${CTL[@]}" model add "$D/many_faces.obj"
row "bad model name" "${CTL[@]}" model add "$D/ok.obj" --name "has space"
row "bad up axis" "${CTL[@]}" model add "$D/ok.obj" --name ok_axis --up sideways
row "scale 0 or negative" "${CTL[@]}" model add "$D/ok.obj" --name ok_scale --scale -1
echo "| **frames** (\`afford recognize\`) | | |"
row "not a file" "${AFF[@]}" recognize "$D/none.png" "${INTR[@]}"
row "PNG header claiming 60000 x 60000" "${AFF[@]}" recognize "$D/huge_header.png" "${INTR[@]}"
row "decompression bomb (8000 x 8000 zeros in 120 KB)" "${AFF[@]}" recognize "$D/bomb.png" "${INTR[@]}"
row "truncated PNG data" "${AFF[@]}" recognize "$D/truncated.png" "${INTR[@]}"
row "intrinsics for another resolution (cx 2000 on 640 x 480)" "${AFF[@]}" recognize "$D/good.png" --fx 525 --fy 525 --cx 2000 --cy 239.5
row "a file of another type" "${AFF[@]}" recognize "$D/small.raw" "${INTR[@]}"
row "depth scale 0" "${AFF[@]}" recognize "$D/good.png" "${INTR[@]}" --depth-scale 0
row "focal length 0" "${AFF[@]}" recognize "$D/good.png" --fx 0 --fy 525 --cx 319.5 --cy 239.5
row "missing intrinsics" "${AFF[@]}" recognize "$D/good.png"
row "unknown model in --models" "${AFF[@]}" recognize "$D/good.png" "${INTR[@]}" --models no-such-model
row "min confidence above 1" "${AFF[@]}" recognize "$D/good.png" "${INTR[@]}" --min-confidence 2
echo "| **labels and requests** (\`affordctl\`) | | |"
row "label an unknown model" "${CTL[@]}" label no-such-model containment upright
row "unknown affordance" "${CTL[@]}" label ok containment-ish upright
row "unknown rule" "${CTL[@]}" label ok containment sometimes
row "pose index out of range" "${CTL[@]}" label ok containment --poses 99=1
row "malformed pose list" "${CTL[@]}" label ok containment --poses one=yes
row "labels file that is not JSON" "${CTL[@]}" label import "$(mesh labels.json '{not json')"
row "delete an unknown model" "${CTL[@]}" model rm no-such-model
row "render a pose that does not exist" "${CTL[@]}" model render ok --pose 99 --out "$D/x.png"
row "job that does not exist" "${CTL[@]}" jobs 12345
row "roll back to a version that does not exist" "${CTL[@]}" classifiers rollback 77
row "train with an unknown descriptor" "${CTL[@]}" train --descriptors colourfulness
