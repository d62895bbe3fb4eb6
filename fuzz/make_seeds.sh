#!/bin/bash
# Seed corpora of the fuzz targets (fuzz/CMakeLists.txt), one folder per target, from
# sample_data/, fuzz/seeds/ and the files the real tools write:
#   fuzz/make_seeds.sh BIN SEEDS
# BIN is the normal build's bin folder (build/bin), SEEDS the folder to fill: SEEDS/<target>/
# and, for the JSON formats, a libFuzzer dictionary SEEDS/<target>.dict of their words. The
# tools run through the pipelines as `make demo` and `make eval` do, plus a small database
# (two objects, few features, a 21-node tree) whose file and index fit the fuzzers' 1 MB;
# their outputs stay in SEEDS/.work, so a second run only collects. Files over 1 MB are left
# out. Needs python3 with PIL (python3-pil, which python3-skimage brings) and sqlite3.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 BIN SEEDS" >&2
  exit 2
fi
BIN=$(cd "$1" && pwd)
mkdir -p "$2"
SEEDS=$(cd "$2" && pwd)
SRC=$(cd "$(dirname "$0")/.." && pwd)
WORK=$SEEDS/.work
JOBS=${JOBS:-2}
PYTHON=${PYTHON:-/usr/bin/python3}
cd "$SRC"

# The pipelines, into WORK (incremental: nothing to do on a second run).
pipeline() {  # name objects images [make variables...]
  local name=$1 objects=$2 images=$3
  shift 3
  make --no-print-directory -f pipelines/ingest.mk OBJECTS="$objects" DB="$WORK/$name/objects.db" \
    WORK="$WORK/$name/work" BIN="$BIN" -j"$JOBS" "$@"
  make --no-print-directory -f pipelines/reconstruct.mk IMAGES="$images" \
    DB="$WORK/$name/objects.db" OUT="$WORK/$name/out" BIN="$BIN" -j"$JOBS"
}

# Small images: the image seeds (JPEG baseline, progressive, grey, CMYK, EXIF-rotated; PNG
# RGB, grey, 1-bit, palette, RGBA, 16-bit; TIFF raw, LZW, grey), a binary PLY, and the
# photos of the small database's two objects.
mkdir -p "$WORK/generated/image" "$WORK/generated/ply" "$WORK/small/objects/card" \
  "$WORK/small/objects/grid" "$WORK/small/photos"
"$PYTHON" - "$WORK" <<'EOF'
import struct, sys
from PIL import Image
work = sys.argv[1]
g = work + "/generated/"
im = Image.open("sample_data/textures/fruits.jpg").convert("RGB").resize((48, 32))
im.save(g + "image/baseline.jpg", quality=75)
im.save(g + "image/progressive.jpg", quality=60, progressive=True)
im.convert("L").save(g + "image/grey.jpg")
im.convert("CMYK").save(g + "image/cmyk.jpg")
exif = Image.Exif()
exif[0x0112] = 6  # orientation: rotate 90 degrees
im.save(g + "image/exif_rotated.jpg", exif=exif)
im.save(g + "image/rgb.png")
im.convert("L").save(g + "image/grey.png")
im.convert("1").save(g + "image/bilevel.png")
im.convert("P", palette=Image.ADAPTIVE, colors=16).save(g + "image/palette.png")
im.convert("RGBA").save(g + "image/rgba.png")
im.convert("I").point(lambda v: v * 256).convert("I;16").save(g + "image/grey16.png")
im.save(g + "image/raw.tif")
im.save(g + "image/lzw.tif", compression="tiff_lzw")
im.convert("L").save(g + "image/grey.tif", compression="packbits")
# A binary little-endian PLY as other programs write them: double x y z, no u v, one quad.
header = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty double x\n"
          "property double y\nproperty double z\nelement face 1\n"
          "property list uchar uint vertex_indices\nend_header\n").encode()
body = b"".join(struct.pack("<3d", *v) for v in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
with open(g + "ply/binary_quad.ply", "wb") as f:
    f.write(header + body + struct.pack("<B4I", 4, 0, 1, 2, 3))
# The small database's objects: the box and the sudoku at 240 px, and photos of them.
box = Image.open("sample_data/objects/box/box.png").convert("RGB").resize((240, 165))
box.save(work + "/small/objects/card/card.png")
grid = Image.open("sample_data/objects/sudoku/sudoku.png").convert("RGB")
grid = grid.resize((240, 240 * grid.height // grid.width))
grid.save(work + "/small/objects/grid/grid.png")
scene = Image.new("RGB", (400, 300), (90, 110, 100))
scene.paste(box, (20, 40))
scene.paste(grid.resize((120, 120 * grid.height // grid.width)), (270, 60))
scene.save(work + "/small/photos/scene.jpg", quality=90)
EOF
cat > "$WORK/small/objects/card/object.json" <<'EOF'
{"name": "card", "kind": "developable", "material": "cardboard", "images": ["card.png"],
 "size_mm": [81, 55.7]}
EOF
cat > "$WORK/small/objects/grid/object.json" <<'EOF'
{"name": "grid", "kind": "developable", "material": "paper", "images": ["grid.png"],
 "size_mm": [120, 120], "stiffness": 1}
EOF

pipeline demo sample_data/objects sample_data/real
pipeline eval sample_data/eval/objects sample_data/eval/images
pipeline small "$WORK/small/objects" "$WORK/small/photos" \
  SFM_FLAGS="--max-features 100 --min-features 20" INDEX_FLAGS="--branching 4 --depth 2"
# The same database in rollback-journal mode, as SQLite files come from elsewhere.
rm -f "$WORK/small/objects_journal.db"
sqlite3 "$WORK/small/objects.db" ".backup '$WORK/small/objects_journal.db'"
sqlite3 "$WORK/small/objects_journal.db" "PRAGMA journal_mode=DELETE; VACUUM;" > /dev/null

# Collection: each file under a name made of its path, those over 1 MB left out.
collect() {  # target files...
  local target=$1 f name
  shift
  mkdir -p "$SEEDS/$target"
  for f in "$@"; do
    [ -f "$f" ] && [ "$(stat -c %s "$f")" -le 1048576 ] || continue
    name=${f#"$WORK"/}
    name=${name#"$SRC"/}
    cp "$f" "$SEEDS/$target/${name//\//_}"
  done
}
find "$SEEDS" -mindepth 1 -maxdepth 1 ! -name .work -exec rm -rf {} +
collect manifest sample_data/objects/*/object.json sample_data/eval/objects/*/object.json \
  fuzz/seeds/manifest/*
collect camera sample_data/eval/images/camera.yml sample_data/real/H1to3p.xml fuzz/seeds/camera/*
collect hypotheses "$WORK"/*/out/*/hypotheses.json
collect warp "$WORK"/*/out/*/warps/*.json
collect result "$WORK"/*/out/*/result.json
collect features "$WORK"/*/work/*/features.feat "$WORK"/*/out/*/features.feat
collect template "$WORK"/*/work/*/template.json
collect index "$WORK"/*/objects.db.rindex
collect objectdb "$WORK"/*/objects.db "$WORK/small/objects_journal.db"
collect image "$WORK"/generated/image/* "$WORK/small/objects/card/card.png" \
  "$WORK/small/photos/scene.jpg"
collect ply "$WORK"/*/out/*/*.ply "$WORK"/*/work/*/points.ply "$WORK"/generated/ply/*

# Dictionaries of the JSON formats: their keys and the words of their string values.
for target in manifest hypotheses warp result template; do
  cat "$SEEDS/$target"/* | grep -oE '"[A-Za-z_][A-Za-z0-9_.-]{0,39}"' | sort -u |
    sed 's/"/\\"/g; s/.*/"&"/' > "$SEEDS/$target.dict"
done

for target in "$SEEDS"/*/; do
  echo "make_seeds: $(basename "$target"): $(ls "$target" | wc -l) seed(s)," \
    "$(du -sk "$target" | cut -f1) KB"
done
