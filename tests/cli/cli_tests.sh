#!/usr/bin/env bash
# End-to-end tests of the command-line programs: usage, exit codes, messages that name the file
# and field, and that a rejected or interrupted render leaves no output (or temporary) file.
# Usage: cli_tests.sh IDVR IDVR_REFERENCE SOURCE_DIR DATA_DIR
# A binary that does not exist is skipped (so the script runs while only one is built).
set -u

fast_bin=${1:-}
reference_bin=${2:-}
source_dir=${3:-}
data_dir=${4:-}

passed=0
failed=0
tmp=$(mktemp -d "${TMPDIR:-/tmp}/idvr-cli-tests.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

pass() { passed=$((passed + 1)); }
fail() {
  failed=$((failed + 1))
  echo "FAIL: $*"
  if [[ -s $tmp/err ]]; then sed 's/^/    stderr: /' "$tmp/err" | head -5; fi
}

# run CMD ARGS...: sets rc; stdout in $tmp/out, stderr in $tmp/err.
run() {
  "$@" >"$tmp/out" 2>"$tmp/err"
  rc=$?
}

check_rc() {  # check_rc NAME EXPECTED
  if [[ $rc -eq $2 ]]; then pass; else fail "$1: exit $rc, expected $2"; fi
}

check_file() {  # check_file NAME PATH: exists and is not empty
  if [[ -s $2 ]]; then pass; else fail "$1: $2 missing or empty"; fi
}

check_no_file() {  # check_no_file NAME PATH
  if [[ ! -e $2 ]]; then pass; else fail "$1: $2 exists but must not"; fi
}

# Neither the output nor a temporary file of the image writer may be left in the folder.
check_no_temporaries() {  # check_no_temporaries NAME FOLDER
  local left=""
  [[ -d $2 ]] && left=$(find "$2" -maxdepth 1 -name '.*.tmp-*' | head -3)
  if [[ -z $left ]]; then pass; else fail "$1: temporary files left: $left"; fi
}

check_err_contains() {  # check_err_contains NAME TEXT
  if grep -qF -- "$2" "$tmp/err"; then pass; else fail "$1: stderr lacks '$2'"; fi
}

check_out_contains() {  # check_out_contains NAME TEXT
  if grep -qF -- "$2" "$tmp/out"; then pass; else fail "$1: stdout lacks '$2'"; fi
}

# Every non-empty stdout line must be a JSON object; prints the number of objects.
json_lines() {
  python3 -c '
import json, sys
count = 0
for line in open(sys.argv[1]):
    if line.strip():
        value = json.loads(line)
        assert isinstance(value, dict), "not an object"
        count += 1
print(count)' "$1"
}

json_field() {  # json_field FILE LINE_INDEX KEY
  python3 -c '
import json, sys
lines = [l for l in open(sys.argv[1]) if l.strip()]
print(json.loads(lines[int(sys.argv[2])])[sys.argv[3]])' "$1" "$2" "$3"
}

# A bad invocation: exit 2, an "idvr: error:" message naming what is wrong, no output left.
check_rejected() {  # check_rejected NAME OUTPUT_PATH TEXT_IN_MESSAGE -- CMD ARGS...
  local name=$1 output=$2 text=$3
  shift 4
  run "$@"
  check_rc "$name" 2
  check_err_contains "$name" "idvr: error: "
  check_err_contains "$name" "$text"
  check_no_file "$name" "$output"
  check_no_temporaries "$name" "$(dirname "$output")"
}

write_scene() {  # write_scene PATH [IMPORTANCE] [EXTRA_TOP_LEVEL_JSON] [FIELD_PATH]
  local importance=${2:-10} extra=${3:-} field=${4:-s_field.nii.gz}
  cat >"$1" <<JSON
{
  "version": 1,
  "volumes": {
    "field": {"path": "$field"},
    "labels": {"path": "s_labels.nii.gz", "role": "labels"}
  },
  "objects": [
    {
      "name": "tumour",
      "importance": $importance,
      "region": {"labels": {"volume": "labels", "values": [3]}},
      "field": "field",
      "transfer_function": {"points": [[0, 1, 0.2, 0.1, 0.0], [1, 1, 0.3, 0.1, 0.9]]}
    }
  ],
  "rest": {
    "field": "field",
    "importance": 1,
    "transfer_function": {"points": [[0, 1, 1, 1, 0.0], [0.3, 0.9, 0.9, 0.8, 0.05], [1, 1, 1, 1, 0.1]]}
  },
  "camera": {"projection": "orthographic", "orbit": {"azimuth": 30, "elevation": 20}},
  "render": {"width": 32, "height": 32},
  $extra
  "compositing": {"mode": "mimp-conical"}
}
JSON
}

test_binary() {  # test_binary BINARY BACKEND_NAME
  local bin=$1 backend=$2
  local dir=$tmp/$backend
  mkdir -p "$dir"
  echo "testing $bin ($backend)"

  # ---- usage -------------------------------------------------------------------------------
  run "$bin" --help
  check_rc "--help" 0
  check_out_contains "--help" "render"
  for sub in render info phantom compare resample version; do
    run "$bin" "$sub" --help
    check_rc "$sub --help" 0
    check_out_contains "$sub --help" "$sub"
  done
  run "$bin" render --help
  check_out_contains "render --help names the frame pattern" "_0000"
  run "$bin"
  check_rc "no subcommand" 2
  check_err_contains "no subcommand" "idvr: error: "
  run "$bin" frobnicate
  check_rc "unknown subcommand" 2
  check_err_contains "unknown subcommand" "(run with --help for usage)"
  [[ $(wc -l <"$tmp/err") -eq 1 ]] && pass || fail "unknown subcommand: $(wc -l <"$tmp/err") lines on stderr"
  run "$bin" render "$dir/x.json" -o "$dir/x.png" --no-such-option
  check_rc "unknown option" 2
  check_no_file "unknown option" "$dir/x.png"
  run "$bin" version
  check_rc "version" 0
  check_out_contains "version names the backend" "$backend"

  # ---- phantom and info --------------------------------------------------------------------
  run "$bin" phantom spheres -o "$dir/s.nii.gz" --size 32
  check_rc "phantom spheres" 0
  check_file "phantom field" "$dir/s_field.nii.gz"
  check_file "phantom labels" "$dir/s_labels.nii.gz"
  check_no_file "phantom writes no unsuffixed file" "$dir/s.nii.gz"
  run "$bin" phantom slab -o "$dir/slab.nrrd" --size 16
  check_rc "phantom slab (one volume)" 0
  check_file "phantom slab" "$dir/slab.nrrd"
  check_rejected "phantom unknown kind" "$dir/cube.nii.gz" "kind" -- \
    "$bin" phantom cube -o "$dir/cube.nii.gz"
  check_rejected "phantom size 1" "$dir/tiny_field.nii.gz" "size" -- \
    "$bin" phantom slab -o "$dir/tiny.nii.gz" --size 1
  # The two volumes of spheres appear together or not at all: the second failing (its data
  # file's name is taken by a folder) takes the first with it; so does a file size limit.
  mkdir -p "$dir/pair/p_labels.raw"
  check_rejected "phantom second volume fails" "$dir/pair/p_field.mhd" "p_labels.raw" -- \
    "$bin" phantom spheres -o "$dir/pair/p.mhd" --size 8
  check_no_file "phantom second volume fails: no first data file" "$dir/pair/p_field.raw"
  check_no_file "phantom second volume fails: no second header" "$dir/pair/p_labels.mhd"
  rmdir "$dir/pair/p_labels.raw"
  run bash -c 'ulimit -f 16; exec "$@"' _ "$bin" phantom spheres \
    -o "$dir/pair/q.nii" --size 24
  check_rc "phantom over the file size limit" 2
  check_no_file "phantom over the file size limit: no field" "$dir/pair/q_field.nii"
  check_no_file "phantom over the file size limit: no labels" "$dir/pair/q_labels.nii"
  check_no_temporaries "phantom over the file size limit" "$dir/pair"
  run "$bin" phantom spheres -o "$dir/pair/p.mhd" --size 8
  check_rc "phantom spheres detached" 0
  run "$bin" info "$dir/pair/p_labels.mhd"
  check_out_contains "phantom spheres detached reads back" "8 x 8 x 8"
  check_no_temporaries "phantom spheres detached" "$dir/pair"

  run "$bin" info "$dir/s_field.nii.gz"
  check_rc "info" 0
  check_out_contains "info dims" "32 x 32 x 32"
  check_out_contains "info type" "float32"
  run "$bin" info "$dir/s_labels.nii.gz"
  check_out_contains "info labels type" "uint8"
  run "$bin" info "$dir/absent.nii.gz"
  check_rc "info missing volume" 2
  check_err_contains "info missing volume" "absent.nii.gz"
  # A raw file with a stated layout: 4x3x2 uint8.
  head -c 24 /dev/zero >"$dir/block.raw"
  run "$bin" info "$dir/block.raw" --raw-dims 4 3 2 --raw-type uint8
  check_rc "info raw" 0
  check_out_contains "info raw dims" "4 x 3 x 2"
  run "$bin" info "$dir/block.raw" --raw-dims 4 3 2 --raw-type complex
  check_rc "info raw bad type" 2
  check_err_contains "info raw bad type" "--raw-type"

  # ---- render ------------------------------------------------------------------------------
  write_scene "$dir/scene.json"
  run "$bin" render "$dir/scene.json" -o "$dir/a.png" --stats
  check_rc "render" 0
  check_file "render png" "$dir/a.png"
  check_no_temporaries "render" "$dir"
  if [[ $(json_lines "$tmp/out" 2>/dev/null) == 1 ]]; then pass; else fail "render --stats: not one JSON object"; fi
  for key in backend width height mode milliseconds footprint_milliseconds rays samples \
    samples_skipped rays_terminated_early frame; do
    if json_field "$tmp/out" 0 "$key" >/dev/null 2>&1; then pass; else fail "--stats lacks $key"; fi
  done
  [[ $(json_field "$tmp/out" 0 backend 2>/dev/null) == "$backend" ]] && pass || fail "--stats backend"
  [[ $(json_field "$tmp/out" 0 width 2>/dev/null) == 32 ]] && pass || fail "--stats width"
  [[ $(json_field "$tmp/out" 0 rays 2>/dev/null) == 1024 ]] && pass || fail "--stats rays != 32*32"
  [[ $(json_field "$tmp/out" 0 mode 2>/dev/null) == mimp-conical ]] && pass || fail "--stats mode"
  # The scene's own orbit camera (azimuth 30, elevation 20) is reported as such.
  [[ $(json_field "$tmp/out" 0 azimuth 2>/dev/null) == 30.0 ]] && pass || fail "--stats azimuth of the scene camera"
  [[ $(json_field "$tmp/out" 0 elevation 2>/dev/null) == 20.0 ]] && pass || fail "--stats elevation of the scene camera"
  # A turntable's azimuths are reported in [0, 360): from 300 in two frames, 300 and 120.
  run "$bin" render "$dir/scene.json" -o "$dir/wrap.png" --frames 2 --azimuth 300 --width 8 \
    --height 8 --stats
  [[ $(json_field "$tmp/out" 1 azimuth 2>/dev/null) == 120.0 ]] && pass || fail "--stats azimuth in [0, 360)"
  run "$bin" render "$dir/scene.json" -o "$dir/wrap.png" --azimuth -30 --width 8 --height 8 --stats
  [[ $(json_field "$tmp/out" 0 azimuth 2>/dev/null) == 330.0 ]] && pass || fail "--stats azimuth of -30 is 330"
  # The scene loader's warnings reach stderr (here: a setting of another sparseness scheme).
  sed 's/"rest": {/"rest": {"sparseness": {"scheme": "opacity", "period": 4},/' "$dir/scene.json" \
    >"$dir/warned.json"
  run "$bin" render "$dir/warned.json" -o "$dir/warned.png"
  check_rc "render with a setting that does nothing" 0
  check_err_contains "render with a setting that does nothing" \
    "idvr: warning: $dir/warned.json: /rest/sparseness/period: "
  # A label that occurs nowhere renders (as without the object) but is warned about, naming it.
  sed 's/"values": \[3\]/"values": [9]/' "$dir/scene.json" >"$dir/label9.json"
  run "$bin" render "$dir/label9.json" -o "$dir/label9.png"
  check_rc "render absent label" 0
  check_file "render absent label" "$dir/label9.png"
  check_err_contains "render absent label" "idvr: warning: $dir/label9.json: /objects/0/region/labels/values: object 'tumour' has no voxels: label 9 occurs nowhere in volume 'labels'"
  run "$bin" render "$dir/scene.json" -o "$dir/a2.png"
  if [[ -s $tmp/err ]]; then fail "render: stderr not empty: $(head -c 300 "$tmp/err")"; else pass; fi

  run "$bin" render "$dir/scene.json" -o "$dir/b.exr" --width 24 --height 16 --mode dvr --stats \
    --aov "$dir/b_aov.exr" --threads 1
  check_rc "render exr + aov" 0
  check_file "render exr" "$dir/b.exr"
  check_file "render aov" "$dir/b_aov.exr"
  [[ $(json_field "$tmp/out" 0 height 2>/dev/null) == 16 ]] && pass || fail "--height not applied"
  [[ $(json_field "$tmp/out" 0 mode 2>/dev/null) == dvr ]] && pass || fail "--mode not applied"
  # More threads than CPUs: the same image, and nothing on stderr (TBB used to print a warning).
  run "$bin" render "$dir/scene.json" -o "$dir/many_threads.png" --width 24 --height 16 \
    --threads 64
  check_rc "render --threads 64" 0
  if [[ ! -s $tmp/err ]]; then pass; else fail "render --threads 64: stderr not empty"; fi
  run "$bin" render "$dir/scene.json" -o "$dir/c.tif"
  check_rc "render tif" 0
  check_file "render tif" "$dir/c.tif"

  # The scene's orbit is azimuth 30, elevation 20: the same angles given explicitly must give
  # the same picture, and another azimuth a different one.
  run "$bin" render "$dir/scene.json" -o "$dir/same.png" --azimuth 30 --elevation 20
  check_rc "render --azimuth" 0
  run "$bin" render "$dir/scene.json" -o "$dir/turned.png" --azimuth 120
  check_rc "render --azimuth 120" 0

  # ---- resample ----------------------------------------------------------------------------
  # Labels on another grid (a 24^3 phantom's, against the 32^3 field): the scene is refused
  # with the command that fixes it, and that command, run as printed, makes a scene that renders.
  # The labels sit in a folder of their own; the hinted output goes beside the scene.
  mkdir -p "$dir/other"
  run "$bin" phantom spheres -o "$dir/other/small.nii.gz" --size 24
  check_rc "phantom spheres 24" 0
  sed 's|"path": "s_labels.nii.gz"|"path": "other/small_labels.nii.gz"|' "$dir/scene.json" \
    >"$dir/other_grid.json"
  run "$bin" render "$dir/other_grid.json" -o "$dir/other_grid.png"
  check_rc "render labels on another grid" 2
  check_err_contains "render labels on another grid" "dims 24x24x24 vs 32x32x32"
  check_err_contains "render labels on another grid" \
    "idvr resample $dir/other/small_labels.nii.gz --like $dir/s_field.nii.gz --interpolation nearest -o $dir/small_labels_resampled.nii.gz"
  check_no_file "render labels on another grid" "$dir/other_grid.png"
  check_err_contains "render labels on another grid" "(then give that file as its path)"
  read -r -a hinted < <(sed -n 's/.*: idvr resample \(.*\) (then give that file as its path)$/resample \1/p' "$tmp/err")
  run "$bin" "${hinted[@]}"
  check_rc "the hinted resample" 0
  check_out_contains "the hinted resample names its output" "$dir/small_labels_resampled.nii.gz (uint8, 32x32x32"
  # 32^3 - 24^3 voxels lie beyond the 24^3 grid.
  check_err_contains "the hinted resample counts the filled voxels" "18944 of 32768 voxels lie outside"
  run "$bin" info "$dir/small_labels_resampled.nii.gz"
  check_out_contains "resampled labels stay uint8" "uint8"
  sed 's/"path": "s_labels.nii.gz"/"path": "small_labels_resampled.nii.gz"/' "$dir/scene.json" \
    >"$dir/resampled.json"
  run "$bin" render "$dir/resampled.json" -o "$dir/resampled.png"
  check_rc "render with resampled labels" 0
  check_file "render with resampled labels" "$dir/resampled.png"
  # Cropped to an 8^3 corner, the spheres' labels are gone: named in a warning.
  run "$bin" phantom slab -o "$dir/corner.nii.gz" --size 8
  run "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/corner.nii.gz" -o "$dir/cropped.nii.gz"
  check_rc "resample that drops labels" 0
  check_err_contains "resample that drops labels" "values in no voxel of the result"
  check_rejected "resample unknown interpolation" "$dir/r1.nii.gz" "--interpolation" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/s_field.nii.gz" -o "$dir/r1.nii.gz" \
    --interpolation cubic
  check_rejected "resample fill outside uint8" "$dir/r2.nii.gz" "--fill" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/corner.nii.gz" -o "$dir/r2.nii.gz" \
    --fill 300
  check_rejected "resample over its input" "$dir/s_labels.nii.gz.missing" "names the input volume" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/s_field.nii.gz" -o "$dir/s_labels.nii.gz"
  check_file "resample over its input leaves the input" "$dir/s_labels.nii.gz"
  check_rejected "resample missing grid volume" "$dir/r3.nii.gz" "absent.nii.gz" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/absent.nii.gz" -o "$dir/r3.nii.gz"
  check_rejected "resample to an image format" "$dir/r4.png" "unsupported volume format" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/s_field.nii.gz" -o "$dir/r4.png"

  # A float volume with a NaN voxel (a 2^3 MetaImage whose cells cover the 32^3 field's grid):
  # refused with the option that substitutes it, which then works; only the grid of --like is
  # read, so its NaN voxels do not matter.
  printf 'ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_FLOAT\nElementSpacing = 16 16 16\nOffset = 7.5 7.5 7.5\nElementDataFile = nan.raw\n' \
    >"$dir/nan.mhd"
  # Seven voxels of 1.0 (0x3f800000) and one NaN (0x7fc00000), little-endian.
  printf '\x00\x00\x80\x3f%.0s' 1 2 3 4 5 6 7 >"$dir/nan.raw"
  printf '\x00\x00\xc0\x7f' >>"$dir/nan.raw"
  check_rejected "resample NaN voxels" "$dir/r5.nii.gz" "give --non-finite replace" -- \
    "$bin" resample "$dir/nan.mhd" --like "$dir/s_field.nii.gz" -o "$dir/r5.nii.gz"
  check_err_contains "resample NaN voxels" "nan.mhd: voxels: 1 non-finite voxel (NaN or Inf), the first at (i,j,k) = (1, 1, 1)"
  run "$bin" resample "$dir/nan.mhd" --like "$dir/s_field.nii.gz" -o "$dir/r5.nii.gz" \
    --non-finite replace --replace-with 7
  check_rc "resample --non-finite replace" 0
  run "$bin" info "$dir/r5.nii.gz"
  check_out_contains "resample --replace-with fills the NaN voxel's cell" "value range: 1 .. 7"
  check_rejected "resample --replace-with alone" "$dir/r6.nii.gz" "--replace-with: needs --non-finite replace" -- \
    "$bin" resample "$dir/nan.mhd" --like "$dir/s_field.nii.gz" -o "$dir/r6.nii.gz" --replace-with 7
  check_rejected "resample unknown non-finite policy" "$dir/r6.nii.gz" "--non-finite: unknown policy 'keep'" -- \
    "$bin" resample "$dir/nan.mhd" --like "$dir/s_field.nii.gz" -o "$dir/r6.nii.gz" --non-finite keep
  run "$bin" info "$dir/nan.mhd"
  check_rc "info on NaN voxels" 0
  check_out_contains "info on NaN voxels" "non-finite voxels: 1 non-finite voxel (NaN or Inf), the first at (i,j,k) = (1, 1, 1); described with NaN as 0"
  check_out_contains "info on NaN voxels" "value range: 0 .. 1"
  run "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/nan.mhd" -o "$dir/r7.nii.gz"
  check_rc "resample like a volume with NaN voxels" 0
  # Labels (0..3) interpolated linearly onto a grid whose centres fall between theirs (10^3
  # voxels of 3.1 from 0.3): warned about; nearest, a grid of the same centres (the 24^3 phantom's
  # lie on the 32^3 one's), or a field, is not.
  printf 'ObjectType = Image\nNDims = 3\nDimSize = 10 10 10\nElementType = MET_FLOAT\nElementSpacing = 3.1 3.1 3.1\nOffset = 0.3 0.3 0.3\nElementDataFile = between.raw\n' \
    >"$dir/between.mhd"
  head -c 4000 /dev/zero >"$dir/between.raw"
  run "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/between.mhd" -o "$dir/r8.nii.gz" \
    --interpolation linear
  check_rc "resample labels linearly" 0
  check_err_contains "resample labels linearly" "the source holds only 4 distinct values, like a label volume"
  check_err_contains "resample labels linearly" "for labels use --interpolation nearest"
  for quiet in "s_labels.nii.gz --like $dir/between.mhd --interpolation nearest" \
    "s_labels.nii.gz --like $dir/other/small_field.nii.gz --interpolation linear" \
    "s_field.nii.gz --like $dir/between.mhd --interpolation linear"; do
    read -r -a args <<<"$quiet"
    run "$bin" resample "$dir/${args[0]}" "${args[@]:1}" -o "$dir/r9.nii.gz"
    check_rc "resample $quiet" 0
    if grep -q "like a label volume" "$tmp/err"; then fail "resample $quiet: warned about labels"; else pass; fi
    rm -f "$dir/r9.nii.gz"
  done

  # Raw files: a raw segmentation on another grid makes the scene print a command that states
  # its layout; run as printed, it writes a NIfTI file that the scene, given it without the
  # "raw" block, renders. A raw --like, and a raw output (whose read-back options are printed).
  run "$bin" phantom spheres -o "$dir/other/raw24.raw" --size 24
  check_rc "phantom spheres 24 raw" 0
  sed 's|"path": "s_labels.nii.gz"|"path": "other/raw24_labels.raw", "raw": {"dims": [24, 24, 24], "type": "uint8"}|' \
    "$dir/scene.json" >"$dir/raw_grid.json"
  run "$bin" render "$dir/raw_grid.json" -o "$dir/raw_grid.png"
  check_rc "render raw labels on another grid" 2
  check_err_contains "render raw labels on another grid" \
    "idvr resample $dir/other/raw24_labels.raw --raw-dims 24 24 24 --raw-type uint8 --like $dir/s_field.nii.gz --interpolation nearest -o $dir/raw24_labels_resampled.nii.gz (then give that file as its path, without the \"raw\" block)"
  read -r -a hinted < <(sed -n 's/.*: idvr resample \(.*\) (then give that file as its path, without the "raw" block)$/resample \1/p' "$tmp/err")
  run "$bin" "${hinted[@]}"
  check_rc "the hinted raw resample" 0
  check_out_contains "the hinted raw resample" "$dir/raw24_labels_resampled.nii.gz (uint8, 32x32x32, the grid of $dir/s_field.nii.gz)"
  check_err_contains "the hinted raw resample counts the filled voxels" "18944 of 32768 voxels lie outside"
  sed 's|"path": "s_labels.nii.gz"|"path": "raw24_labels_resampled.nii.gz"|' "$dir/scene.json" \
    >"$dir/raw_resampled.json"
  run "$bin" render "$dir/raw_resampled.json" -o "$dir/raw_resampled.png"
  check_rc "render with raw labels resampled" 0
  run "$bin" compare "$dir/raw_resampled.png" "$dir/resampled.png" --threshold 0
  check_rc "raw and NIfTI labels resample alike" 0
  run "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/other/raw24_field.raw" \
    --like-raw-dims 24 24 24 --like-raw-type float32 -o "$dir/r10.nii.gz"
  check_rc "resample like a raw volume" 0
  check_out_contains "resample like a raw volume" "(uint8, 24x24x24, the grid of $dir/other/raw24_field.raw)"
  check_rejected "resample like a raw volume without its layout" "$dir/r11.nii.gz" "--like-raw-dims" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/other/raw24_field.raw" -o "$dir/r11.nii.gz"
  check_rejected "resample --like-raw-type alone" "$dir/r11.nii.gz" "--like-raw-dims X Y Z" -- \
    "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/s_field.nii.gz" --like-raw-type uint8 -o "$dir/r11.nii.gz"
  check_rejected "resample a raw volume of the wrong size" "$dir/r11.nii.gz" "raw24_labels.raw: size" -- \
    "$bin" resample "$dir/other/raw24_labels.raw" --raw-dims 24 24 23 --like "$dir/s_field.nii.gz" -o "$dir/r11.nii.gz"
  check_rejected "resample --raw-spacing 0" "$dir/r11.nii.gz" "--raw-spacing: spacing must be positive" -- \
    "$bin" resample "$dir/other/raw24_labels.raw" --raw-dims 24 24 24 --raw-spacing 1 0 1 --like "$dir/s_field.nii.gz" -o "$dir/r11.nii.gz"
  run "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/s_field.nii.gz" -o "$dir/r12.raw"
  check_rc "resample to raw" 0
  check_out_contains "resample to raw says how to read it" "$dir/r12.raw (uint8, 32x32x32, the grid of $dir/s_field.nii.gz; raw, no header: read it with --raw-dims 32 32 32 --raw-type uint8)"
  if grep -q "keeps no origin" "$tmp/err"; then fail "resample to raw on a unit grid: warned about placement"; else pass; fi
  run "$bin" resample "$dir/s_labels.nii.gz" --like "$dir/between.mhd" -o "$dir/r13.raw"
  check_rc "resample to raw off the origin" 0
  check_out_contains "resample to raw states the spacing" "read it with --raw-dims 10 10 10 --raw-type uint8 --raw-spacing 3.1 3.1 3.1)"
  check_err_contains "resample to raw off the origin" "a raw file keeps no origin or direction"
  run "$bin" info "$dir/r13.raw" --raw-dims 10 10 10 --raw-type uint8 --raw-spacing 3.1 3.1 3.1
  check_rc "the raw result reads back as printed" 0

  # ---- compare -----------------------------------------------------------------------------
  run "$bin" compare "$dir/a.png" "$dir/a.png"
  check_rc "compare identical" 0
  if [[ $(json_lines "$tmp/out" 2>/dev/null) == 1 ]]; then pass; else fail "compare: not JSON"; fi
  [[ $(json_field "$tmp/out" 0 max_abs_error 2>/dev/null) == 0.0 ]] && pass || fail "compare identical: max error not 0"
  run "$bin" compare "$dir/a.png" "$dir/same.png"
  check_rc "explicit scene orbit angles reproduce the scene camera" 0
  run "$bin" compare "$dir/a.png" "$dir/turned.png" --diff "$dir/diff.png"
  check_rc "compare different" 1
  check_file "compare --diff" "$dir/diff.png"
  run "$bin" compare "$dir/a.png" "$dir/turned.png" --threshold 1
  check_rc "compare different within threshold 1" 0
  run "$bin" compare "$dir/a.png" "$dir/absent.png"
  check_rc "compare missing file" 2
  check_err_contains "compare missing file" "absent.png"
  run "$bin" compare "$dir/a.png" "$dir/b.exr"
  check_rc "compare different sizes" 2
  # A truncated PNG: one line naming the file (libpng printed a line of its own and the reason
  # took two more).
  head -c 60 "$dir/a.png" >"$dir/cut.png"
  run "$bin" compare "$dir/a.png" "$dir/cut.png"
  check_rc "compare truncated PNG" 2
  check_err_contains "compare truncated PNG" "idvr: error: $dir/cut.png: cannot read image: the PNG file is truncated"
  [[ $(wc -l <"$tmp/err") -eq 1 ]] && pass || fail "compare truncated PNG: $(wc -l <"$tmp/err") lines on stderr"

  # ---- frames ------------------------------------------------------------------------------
  run "$bin" render "$dir/scene.json" -o "$dir/turn.png" --frames 3 --stats
  check_rc "turntable" 0
  for i in 0000 0001 0002; do check_file "turntable frame $i" "$dir/turn_$i.png"; done
  check_no_file "turntable frame 0003" "$dir/turn_0003.png"
  check_no_file "turntable writes no unnumbered file" "$dir/turn.png"
  if [[ $(json_lines "$tmp/out" 2>/dev/null) == 3 ]]; then pass; else fail "turntable --stats: not 3 objects"; fi
  [[ $(json_field "$tmp/out" 2 frame 2>/dev/null) == 2 ]] && pass || fail "turntable frame index"
  # Frame 0 of the turntable is the scene camera; frame 1 is 120 degrees on.
  run "$bin" compare "$dir/a.png" "$dir/turn_0000.png"
  check_rc "turntable frame 0 is the scene view" 0
  run "$bin" render "$dir/scene.json" -o "$dir/turned150.png" --azimuth 150
  run "$bin" compare "$dir/turned150.png" "$dir/turn_0001.png"
  check_rc "turntable frame 1 is 120 degrees on" 0

  # A time series of two steps; --time-range renders a time sequence with the scene camera.
  cat >"$dir/series.json" <<JSON
{
  "version": 1,
  "volumes": {
    "field": {"paths": ["s_field.nii.gz", "slab_field.nii.gz"]},
    "labels": {"path": "s_labels.nii.gz", "role": "labels"}
  },
  "times": [0, 5],
  "objects": [{"name": "tumour", "importance": 10,
               "region": {"labels": {"volume": "labels", "values": [3]}}, "field": "field",
               "transfer_function": {"points": [[0, 1, 0.2, 0.1, 0.0], [1, 1, 0.3, 0.1, 0.9]]}}],
  "rest": {"field": "field", "importance": 1,
           "transfer_function": {"points": [[0, 1, 1, 1, 0.0], [1, 1, 1, 1, 0.2]]}},
  "camera": {"projection": "orthographic", "orbit": {"azimuth": 30, "elevation": 20}},
  "render": {"width": 32, "height": 32}
}
JSON
  run "$bin" phantom slab -o "$dir/slab_field.nii.gz" --size 32
  run "$bin" render "$dir/series.json" -o "$dir/seq.png" --time-range 0 5 --frames 3 --stats
  check_rc "time sequence" 0
  for i in 0000 0001 0002; do check_file "time sequence frame $i" "$dir/seq_$i.png"; done
  [[ $(json_field "$tmp/out" 1 time 2>/dev/null) == 2.5 ]] && pass || fail "time sequence: frame 1 not at t=2.5"
  run "$bin" render "$dir/series.json" -o "$dir/t0.png" --time 0
  run "$bin" render "$dir/series.json" -o "$dir/t5.png" --time 5
  run "$bin" compare "$dir/t0.png" "$dir/seq_0000.png"
  check_rc "time sequence starts at T0" 0
  run "$bin" compare "$dir/t5.png" "$dir/seq_0002.png"
  check_rc "time sequence ends at T1" 0
  run "$bin" compare "$dir/t0.png" "$dir/t5.png"
  check_rc "--time picks the step" 1
  check_rejected "--time-range without --frames" "$dir/seq2.png" "--time-range" -- \
    "$bin" render "$dir/series.json" -o "$dir/seq2.png" --time-range 0 5
  run "$bin" render "$dir/series.json" -o "$dir/seq3.png" --time-range 0 --frames 2
  check_rc "--time-range with one value" 2
  check_no_file "--time-range with one value" "$dir/seq3_0000.png"

  # ---- bad input: exit 2, the file/field named, no output ----------------------------------
  local out=$dir/bad.png
  check_rejected "missing scene file" "$out" "no-such-scene.json" -- \
    "$bin" render "$dir/no-such-scene.json" -o "$out"
  printf '{"version": 1, "volumes": {' >"$dir/malformed.json"
  check_rejected "malformed JSON" "$out" "malformed.json" -- \
    "$bin" render "$dir/malformed.json" -o "$out"
  # TIFF goes through a module loaded on demand: without it, the render is refused before the
  # scene is even read (its field file does not exist here), naming the output and module. PNG
  # output is written with libpng, EXR output with OpenEXR: neither needs the module.
  write_scene "$dir/no-field.json" 10 "" "no-such-field.nii.gz"
  check_rejected "image module missing" "$dir/bad.tif" "cannot load the image library" -- \
    env IDVR_IMAGE_LIBRARY="$dir/no-such-module.so" "$bin" render "$dir/no-field.json" -o "$dir/bad.tif"
  check_err_contains "image module missing names the output" "bad.tif"
  check_err_contains "image module missing names the module" "no-such-module.so"
  # A shared library that is not idvr's module is refused too (and unloaded again).
  local zlib
  zlib=$(ldd "$bin" | grep -o '/[^ ]*libz\.so[^ ]*' | head -1)
  if [[ -n $zlib ]]; then
    check_rejected "image module of another kind" "$dir/bad.tif" "not an idvr image module" -- \
      env IDVR_IMAGE_LIBRARY="$zlib" "$bin" render "$dir/no-field.json" -o "$dir/bad.tif"
  fi
  # A module named relative to the current folder is loaded from there (dlopen alone would
  # search the library path for a name without a slash).
  local module
  module=$(find "$(dirname "$bin")/.." -maxdepth 2 -name libidvr_oiio.so | head -1)
  if [[ -n $module ]]; then
    run bash -c 'cd "$(dirname "$1")" && IDVR_IMAGE_LIBRARY=libidvr_oiio.so "$2" render "$3" -o "$4"' \
      _ "$module" "$bin" "$dir/scene.json" "$dir/relative-module.tif"
    check_rc "image module by a relative name" 0
    check_file "image module by a relative name" "$dir/relative-module.tif"
  else
    fail "image module: libidvr_oiio.so not found near $bin"
  fi
  # PNG and EXR output (AOVs too) do not need the module at all: a missing one changes nothing.
  run env IDVR_IMAGE_LIBRARY="$dir/no-such-module.so" "$bin" render "$dir/scene.json" \
    -o "$dir/without-module.png"
  check_rc "PNG output without the image module" 0
  check_file "PNG output without the image module" "$dir/without-module.png"
  run env IDVR_IMAGE_LIBRARY="$dir/no-such-module.so" "$bin" render "$dir/scene.json" \
    -o "$dir/without-module.exr" --aov "$dir/without-module-aov.exr"
  check_rc "EXR output without the image module" 0
  check_file "EXR output without the image module" "$dir/without-module.exr"
  check_file "EXR AOVs without the image module" "$dir/without-module-aov.exr"
  sed 's/"compositing"/"compositng"/' "$dir/scene.json" >"$dir/unknown-key.json"
  check_rejected "unknown key" "$out" "compositng" -- "$bin" render "$dir/unknown-key.json" -o "$out"
  check_err_contains "unknown key names the file" "unknown-key.json"
  write_scene "$dir/importance0.json" 0
  check_rejected "importance 0" "$out" "importance" -- "$bin" render "$dir/importance0.json" -o "$out"
  check_err_contains "importance 0 names the path" "/objects/0/importance"
  check_err_contains "importance 0 names the file" "importance0.json"
  write_scene "$dir/missing-volume.json" 10 "" "absent_field.nii.gz"
  check_rejected "missing volume file" "$out" "absent_field.nii.gz" -- \
    "$bin" render "$dir/missing-volume.json" -o "$out"
  check_rejected "width 0" "$out" "--width" -- "$bin" render "$dir/scene.json" -o "$out" --width 0
  check_rejected "width 20000" "$out" "--width" -- \
    "$bin" render "$dir/scene.json" -o "$out" --width 20000
  check_rejected "height -3" "$out" "--height" -- \
    "$bin" render "$dir/scene.json" -o "$out" --height -3
  check_rejected "unknown mode" "$out" "--mode" -- \
    "$bin" render "$dir/scene.json" -o "$out" --mode fancy
  check_err_contains "unknown mode lists the valid modes" "mimp-conical"
  check_rejected "unsupported extension" "$dir/bad.bmp" ".bmp" -- \
    "$bin" render "$dir/scene.json" -o "$dir/bad.bmp"
  check_err_contains "unsupported extension names the option" "--output"
  check_rejected "aov not exr" "$out" "--aov" -- \
    "$bin" render "$dir/scene.json" -o "$out" --aov "$dir/bad_aov.png"
  check_rejected "output folder missing" "$dir/nowhere/x.png" "nowhere" -- \
    "$bin" render "$dir/scene.json" -o "$dir/nowhere/x.png"
  check_rejected "frames 0" "$dir/bad_0000.png" "--frames" -- \
    "$bin" render "$dir/scene.json" -o "$out" --frames 0
  check_rejected "frames 100001" "$dir/bad_0000.png" "--frames" -- \
    "$bin" render "$dir/scene.json" -o "$out" --frames 100001
  check_rejected "threads -1" "$out" "--threads" -- \
    "$bin" render "$dir/scene.json" -o "$out" --threads -1
  check_rejected "azimuth nan" "$out" "--azimuth" -- \
    "$bin" render "$dir/scene.json" -o "$out" --azimuth nan
  check_rejected "elevation inf" "$out" "--elevation" -- \
    "$bin" render "$dir/scene.json" -o "$out" --elevation inf
  check_rejected "distance 0" "$out" "--distance" -- \
    "$bin" render "$dir/scene.json" -o "$out" --distance 0
  check_rejected "time nan" "$out" "--time" -- \
    "$bin" render "$dir/scene.json" -o "$out" --time nan
  check_rejected "width not a number" "$out" "--width" -- \
    "$bin" render "$dir/scene.json" -o "$out" --width many

  # ---- outputs: a failed write or a clash leaves no file -----------------------------------
  # A file size limit of 1 KiB: the EXR and TIFF writers can report success for a file whose
  # last bytes never reached the disk; the program must notice (exit 2) and leave no file, and an
  # AOV that fails takes the frame's image with it.
  limited() { run bash -c 'ulimit -f 1; exec "$@"' _ "$@"; }
  mkdir -p "$dir/limit"
  limited "$bin" render "$dir/scene.json" -o "$dir/limit/l.png" --aov "$dir/limit/l_aov.exr" \
    --width 8 --height 8
  check_rc "aov write over the file size limit" 2
  check_err_contains "aov write over the file size limit" "l_aov.exr"
  check_no_file "aov write over the file size limit" "$dir/limit/l_aov.exr"
  check_no_file "aov write over the file size limit takes the image" "$dir/limit/l.png"
  limited "$bin" render "$dir/scene.json" -o "$dir/limit/f.png" --aov "$dir/limit/f_aov.exr" \
    --width 8 --height 8 --frames 3
  check_rc "aov frames over the file size limit" 2
  for i in 0000 0001 0002; do
    check_no_file "aov frames over the file size limit" "$dir/limit/f_aov_$i.exr"
    check_no_file "aov frames over the file size limit" "$dir/limit/f_$i.png"
  done
  for ext in exr tif; do
    limited "$bin" render "$dir/scene.json" -o "$dir/limit/m.$ext" --width 16 --height 16
    check_rc "$ext output over the file size limit" 2
    check_no_file "$ext output over the file size limit" "$dir/limit/m.$ext"
    check_err_contains "$ext output over the file size limit names the output" "m.$ext"
    # The writers' messages named their hidden temporaries, gone by the time the user reads it.
    if grep -q '\.tmp-' "$tmp/err"; then
      fail "$ext output over the file size limit: the message names a temporary: $(head -c 300 "$tmp/err")"
    else pass; fi
  done
  run "$bin" compare "$dir/a.png" "$dir/turned.png" --diff "$dir/limit/d.tif"
  check_file "compare --diff tif" "$dir/limit/d.tif"
  rm -f "$dir/limit/d.tif"
  limited "$bin" compare "$dir/a.png" "$dir/turned.png" --diff "$dir/limit/d.tif"
  check_rc "compare --diff over the file size limit" 2
  check_no_file "compare --diff over the file size limit" "$dir/limit/d.tif"
  check_no_temporaries "file size limit" "$dir/limit"
  # Every numbered name is checked before the first frame is rendered.
  mkdir -p "$dir/fdir_0001.png"
  check_rejected "a later frame's name is a folder" "$dir/fdir_0000.png" "fdir_0001.png" -- \
    "$bin" render "$dir/scene.json" -o "$dir/fdir.png" --frames 3
  check_err_contains "a later frame's name is a folder" "is a folder"
  # 10000 frames are 0000..9999: four digits still.
  mkdir -p "$dir/four_9999.png" "$dir/four_00000.png"
  check_rejected "names of 10000 frames have four digits" "$dir/four_0000.png" "four_9999.png" -- \
    "$bin" render "$dir/scene.json" -o "$dir/four.png" --frames 10000
  # Past 10000 frames every name has the last one's five digits, so that the names sort.
  mkdir -p "$dir/long_00007.png"
  check_rejected "names of a long sequence have the last name's digits" "$dir/long_00000.png" \
    "long_00007.png" -- "$bin" render "$dir/scene.json" -o "$dir/long.png" --frames 10001
  mkdir -p "$dir/fdir_aov_0002.exr"
  check_rejected "a later AOV's name is a folder" "$dir/fdir2_0000.png" "--aov" -- \
    "$bin" render "$dir/scene.json" -o "$dir/fdir2.png" --aov "$dir/fdir_aov.exr" --frames 3
  # A folder that says it is writable but takes no file: refused before rendering.
  if [[ -d /proc/self ]]; then
    check_rejected "aov in a folder that takes no file" "$dir/okp.png" "--aov" -- \
      "$bin" render "$dir/scene.json" -o "$dir/okp.png" --aov /proc/x.exr
  fi
  # --aov naming the --output file in another spelling (relative / absolute, through a link).
  ln -sfn "$dir" "$dir/link"
  run bash -c 'cd "$1" && shift && exec "$@"' _ "$dir" "$bin" render scene.json -o same.exr \
    --aov "$dir/same.exr"
  check_rc "aov is the output, spelled absolute" 2
  check_err_contains "aov is the output, spelled absolute" "--aov"
  check_no_file "aov is the output, spelled absolute" "$dir/same.exr"
  check_rejected "aov is the output, through a link" "$dir/same.exr" "same file as --output" -- \
    "$bin" render "$dir/scene.json" -o "$dir/same.exr" --aov "$dir/link/same.exr"
  cp "$dir/a.png" "$dir/cmp_a.png"
  cp "$dir/turned.png" "$dir/cmp_b.png"
  local sum_a
  sum_a=$(cksum <"$dir/cmp_a.png")
  run "$bin" compare "$dir/cmp_a.png" "$dir/cmp_b.png" --diff "$dir/link/cmp_a.png"
  check_rc "compare --diff is an input" 2
  check_err_contains "compare --diff is an input" "--diff"
  [[ $(cksum <"$dir/cmp_a.png") == "$sum_a" ]] && pass || fail "compare --diff overwrote an input"
  run bash -c 'cd "$1" && shift && exec "$@"' _ "$dir" "$bin" compare cmp_a.png cmp_b.png \
    --diff "$dir/cmp_b.png"
  check_rc "compare --diff is the other input" 2
  # An empty name is refused, naming the option, not taken as "not given".
  check_rejected "empty --aov" "$dir/empty.png" "--aov" -- \
    "$bin" render "$dir/scene.json" -o "$dir/empty.png" --aov ""
  run "$bin" compare "$dir/a.png" "$dir/turned.png" --diff ""
  check_rc "empty --diff" 2
  check_err_contains "empty --diff" "--diff"
  check_rejected "empty --output" "$dir/empty.png" "--output" -- "$bin" render "$dir/scene.json" -o ""

  # ---- numbers are decimal: a leading 0 is not octal --------------------------------------
  run "$bin" render "$dir/scene.json" -o "$dir/dec.png" --width 010 --height 08 --stats
  check_rc "decimal --width 010 --height 08" 0
  [[ $(json_field "$tmp/out" 0 width 2>/dev/null) == 10 ]] && pass || fail "--width 010 is not 10"
  [[ $(json_field "$tmp/out" 0 height 2>/dev/null) == 8 ]] && pass || fail "--height 08 is not 8"
  run "$bin" render "$dir/scene.json" -o "$dir/dec10.png" --frames 010 --width 4 --height 4
  check_rc "decimal --frames 010" 0
  check_file "decimal --frames 010 writes frame 9" "$dir/dec10_0009.png"
  check_rejected "hexadecimal --width" "$dir/hex.png" "--width" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hex.png" --width 0x10
  # Floating-point options are decimal too: no hex floats, no inf / nan spellings.
  check_rejected "hexadecimal --azimuth" "$dir/hex.png" "--azimuth: '0x10' is not a decimal number" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hex.png" --azimuth 0x10
  check_rejected "hexadecimal --elevation" "$dir/hex.png" "--elevation: '0x1p3' is not a decimal number" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hex.png" --elevation 0x1p3
  check_rejected "azimuth infinity" "$dir/hex.png" "--azimuth: 'infinity' is not a decimal number" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hex.png" --azimuth infinity
  check_rejected "distance 1e400" "$dir/hex.png" "--distance: '1e400' is out of range" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hex.png" --distance 1e400
  check_rejected "hexadecimal --time" "$dir/hex.png" "--time: '0x0' is not a decimal number" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hex.png" --time 0x0
  check_rejected "hexadecimal --time-range" "$dir/hexr_0000.png" "--time-range: '0x1' is not a decimal number" -- \
    "$bin" render "$dir/scene.json" -o "$dir/hexr.png" --frames 2 --time-range 0 0x1
  run "$bin" compare "$dir/a.png" "$dir/a.png" --threshold 0x1
  check_rc "hexadecimal --threshold" 2
  check_err_contains "hexadecimal --threshold" "--threshold: '0x1' is not a decimal number"
  run "$bin" info "$dir/block.raw" --raw-dims 4 3 2 --raw-spacing 1 0x1 1
  check_rc "hexadecimal --raw-spacing" 2
  check_err_contains "hexadecimal --raw-spacing" "--raw-spacing: '0x1' is not a decimal number"
  run "$bin" render "$dir/scene.json" -o "$dir/decf.png" --azimuth 30. --elevation .5 \
    --distance 2.5E+2 --width 4 --height 4
  check_rc "decimal floats" 0
  head -c 100 /dev/zero >"$dir/ten.raw"
  run "$bin" info "$dir/ten.raw" --raw-dims 010 010 01
  check_rc "decimal --raw-dims" 0
  check_out_contains "decimal --raw-dims" "10 x 10 x 1"
  run "$bin" phantom slab -o "$dir/dec.nii.gz" --size 010
  run "$bin" info "$dir/dec.nii.gz"
  check_out_contains "decimal --size" "10 x 10 x 10"
  run "$bin" info "$dir/block.raw" --raw-dims 4 3 2 --raw-header-bytes -10
  check_rc "negative --raw-header-bytes" 2
  check_err_contains "negative --raw-header-bytes" "--raw-header-bytes: must not be negative"

  # ---- option messages name the option ----------------------------------------------------
  check_rejected "time range too wide" "$dir/wide_0000.png" "--time-range" -- \
    "$bin" render "$dir/scene.json" -o "$dir/wide.png" --frames 2 --time-range -1e308 1e308
  # A camera that the orbit options make impossible names them, not the scene's camera.
  check_rejected "orbit distance too small" "$dir/near.png" "--distance: " -- \
    "$bin" render "$dir/scene.json" -o "$dir/near.png" --distance 1e-300
  if grep -qF "scene.json" "$tmp/err" || grep -qF "camera: camera" "$tmp/err"; then
    fail "orbit distance too small: message names the scene's camera"
  else pass; fi
  run "$bin" render "$dir/scene.json" -o "$dir/el.png" --elevation 270 --width 8 --height 8
  if [[ $rc -ne 0 ]]; then  # (a renderable pole once the orbit camera handles it)
    check_rc "elevation 270" 2
    check_err_contains "elevation 270 names the option" "--elevation"
    if grep -qF "scene.json" "$tmp/err"; then fail "elevation 270 names the scene"; else pass; fi
    if grep -qF "camera/up: camera/up" "$tmp/err"; then fail "elevation 270: field twice"; else pass; fi
  fi
  check_rejected "phantom upper-case extension" "$dir/up.NII" ".nii" -- \
    "$bin" phantom slab -o "$dir/up.NII" --size 4
  if grep -qF ".tmp-" "$tmp/err"; then fail "phantom upper-case extension names a temporary"; else pass; fi
  check_rejected "phantom size names the option" "$dir/tiny2.nii.gz" "--size" -- \
    "$bin" phantom slab -o "$dir/tiny2.nii.gz" --size 1

  # ---- interruption: exit 143, no partial or temporary file --------------------------------
  mkdir -p "$dir/interrupt"
  "$bin" render "$dir/scene.json" -o "$dir/interrupt/f.png" --frames 100000 --width 64 \
    --height 64 >/dev/null 2>"$tmp/err" &
  local pid=$!
  sleep 1.5
  kill -TERM "$pid"
  wait "$pid"
  rc=$?
  check_rc "SIGTERM during a turntable" 143
  check_no_temporaries "SIGTERM" "$dir/interrupt"
  local written
  written=$(find "$dir/interrupt" -name 'f_*.png' | wc -l)
  if [[ $written -lt 100000 ]]; then pass; else fail "SIGTERM did not stop the turntable"; fi
  # Every frame that was written is complete: each is a whole PNG (signature, every chunk's CRC,
  # IEND last; checked in one process, as a turntable of 64x64 frames writes hundreds in 1.5 s),
  # and the first and the newest two (the last ones written before the signal) decode.
  local bad=0 frame
  local frames=()
  mapfile -t frames < <(find "$dir/interrupt" -name 'f_*.png' | sort)
  if [[ ${#frames[@]} -gt 0 ]]; then
    python3 - "${frames[@]}" <<'PY' || bad=$((bad + 1))
import struct, sys, zlib
broken = []
for name in sys.argv[1:]:
    data = open(name, "rb").read()
    ok, at, last = data[:8] == b"\x89PNG\r\n\x1a\n", 8, b""
    while ok and at + 12 <= len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + length]
        crc = data[at + 8 + length:at + 12 + length]
        ok = len(body) == length and len(crc) == 4 and \
            struct.unpack(">I", crc)[0] == zlib.crc32(kind + body)
        at, last = at + 12 + length, kind
    if not (ok and last == b"IEND" and at == len(data)):
        broken.append(name)
if broken:
    print("incomplete PNG:", *broken, file=sys.stderr)
    sys.exit(1)
PY
    for frame in "${frames[0]}" "${frames[@]: -2}"; do
      "$bin" compare "$frame" "$frame" >/dev/null 2>&1 || bad=$((bad + 1))
    done
  fi
  if [[ $bad -eq 0 ]]; then pass; else fail "SIGTERM: written frames are incomplete or do not decode"; fi
}

# The scenes in examples/ against the real data, small, with the reference backend.
test_examples() {  # test_examples BINARY
  local bin=$1 scene
  [[ -d $data_dir && -d $source_dir/examples ]] || { echo "skipping examples: no data"; return; }
  for scene in "$source_dir"/examples/*.json; do
    [[ -e $scene ]] || continue
    run "$bin" render "$scene" -o "$tmp/example.png" --width 64 --height 64 --data "$data_dir"
    check_rc "example $(basename "$scene")" 0
    check_file "example $(basename "$scene")" "$tmp/example.png"
    rm -f "$tmp/example.png"
  done
}

tested=0
if [[ -n $reference_bin && -x $reference_bin ]]; then
  test_binary "$reference_bin" reference
  test_examples "$reference_bin"
  tested=$((tested + 1))
fi
if [[ -n $fast_bin && -x $fast_bin ]]; then
  test_binary "$fast_bin" fast
  tested=$((tested + 1))
fi
if [[ $tested -eq 0 ]]; then fail "neither '$fast_bin' nor '$reference_bin' is an executable"; fi

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
