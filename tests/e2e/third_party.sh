#!/usr/bin/env bash
# third_party.sh TOONKIT DATA_DIR OUT_DIR
# Issue #15, "Test on files you did not write": renders the real third-party glTF files in
# tests/data/third_party (origins and licences in its README.md) at 96x72 with HBToon's
# default materials and checks what a user would see:
#  - every good file exits 0 and writes a PNG whose object covers 1-95% of the frame and is
#    not black (tests/e2e/png_coverage.py);
#  - the two broken files (BoxWithInfinites, IndexOutOfRange) exit 1 with one line on stderr
#    naming the file, and write nothing;
#  - the features toonkit does not use are named in a warning (textures other than the base
#    colour, KHR_materials_*), points and lines are either refused by name or warned about;
#  - base colour textures are used (issue #16): the picture has the texture's colours, and
#    a sampler's wrap mode changes it;
#  - compressed meshes (EXT_meshopt_compression, Draco with KHR_mesh_quantization) are
#    decoded and not called unused;
#  - real behaviour: morph animation, mesh weights, skinning animation (a skinned, textured
#    character's named animations too) and the orthographic
#    camera change the picture (toonkit diff exits 1, FAILURE), and BoxTextured's .glb and
#    data-URI copies render the same (toonkit diff PASS).
set -u
toonkit=$1 data=$2 out=$3
here=$(cd "$(dirname "$0")" && pwd)
fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
rm -rf "$out"
mkdir -p "$out"
size=(--width 96 --height 72)

# render NAME FILE [OPTIONS...]: $out/NAME.png, $out/NAME.err, status in $status
render() {
  local name=$1 file=$2
  shift 2
  "$toonkit" render "$data/$file" -o "$out/$name.png" "${size[@]}" "$@" > "$out/$name.out" 2> "$out/$name.err"
  status=$?
}
# good NAME FILE [OPTIONS...]: renders, exit 0, a PNG that shows an object
good() {
  local name=$1
  render "$@"
  check "$name: exit 0 (got $status: $(head -c 300 "$out/$name.err"))" "[[ $status == 0 ]]"
  check "$name: PNG written" "[[ -s '$out/$name.png' ]]"
  if [[ -s "$out/$name.png" ]]; then
    local cov
    cov=$(python3 "$here/png_coverage.py" "$out/$name.png")
    echo "$name: $cov"
    local c=${cov#coverage=}; c=${c%% *}
    local l=${cov##*mean_luma=}
    check "$name: the object covers 1-95% of the frame ($cov)" \
      "awk -v c=$c 'BEGIN { exit !(c >= 0.01 && c <= 0.95) }'"
    check "$name: the object is not black ($cov)" "awk -v l=$l 'BEGIN { exit !(l > 40) }'"
  fi
}
# textured NAME: the render has the many colours of a texture (an untextured toon object
# has a few flat bands)
textured() {
  local cov d
  cov=$(python3 "$here/png_coverage.py" "$out/$1.png")
  d=${cov##*distinct=}; d=${d%% *}
  check "$1: textured, over 20 distinct colours ($cov)" "[[ $d -gt 20 ]]"
  check "$1: no warning that its base colour texture is unused" "! grep -qi 'baseColorTexture.*not used\|textures are not used:.*baseColor' '$out/$1.err'"
}
# bad NAME FILE: exit 1, one line naming the file, nothing written
bad() {
  local name=$1 file=$2
  render "$name" "$file"
  check "$name: exit 1 (got $status)" "[[ $status == 1 ]]"
  check "$name: one line on stderr (got $(wc -l < "$out/$name.err"))" "[[ \$(wc -l < '$out/$name.err') == 1 ]]"
  check "$name: the message names the file ($(cat "$out/$name.err"))" "grep -qF '$(basename "$file")' '$out/$name.err'"
  check "$name: no output written" "[[ ! -e '$out/$name.png' ]] && ! ls -a '$out' | grep -q '^\.tmp'"
}
# warns NAME PATTERN WHAT: stderr of NAME has a warning line matching PATTERN
warns() {
  check "$1: a warning names $3" "grep -iE 'warning:.*$2' '$out/$1.err' > /dev/null"
}
# differ A B WHAT: toonkit diff says FAILURE (exit 1) / same A B WHAT: PASS (exit 0)
differ() {
  "$toonkit" diff "$out/$1.png" "$out/$2.png" > "$out/diff_$1_$2.txt" 2>&1
  local s=$?
  check "$3: $1 and $2 differ (toonkit diff exit $s, want 1: $(tail -1 "$out/diff_$1_$2.txt"))" "[[ $s == 1 ]]"
}
same() {
  "$toonkit" diff "$out/$1.png" "$out/$2.png" > "$out/diff_$1_$2.txt" 2>&1
  local s=$?
  check "$3: $1 and $2 agree (toonkit diff exit $s: $(tail -1 "$out/diff_$1_$2.txt"))" \
    "[[ $s == 0 ]] && [[ \$(tail -1 '$out/diff_$1_$2.txt') == PASS ]]"
}

# Morph targets with an animation of their weights (Khronos AnimatedMorphCube, SimpleMorph).
good amc AnimatedMorphCube/AnimatedMorphCube.gltf
check "amc: a note says the file has an animation and which pose is shown" "grep -q 'animation' '$out/amc.err'"
good amc_t05 AnimatedMorphCube/AnimatedMorphCube.gltf --time 0.5
good amc_t1 AnimatedMorphCube/AnimatedMorphCube.gltf --time 1
differ amc amc_t1 "AnimatedMorphCube --time 1 vs its stored pose"
differ amc_t05 amc_t1 "AnimatedMorphCube --time 0.5 vs --time 1"
good simplemorph SimpleMorph/SimpleMorph.gltf
good simplemorph_t1 SimpleMorph/SimpleMorph.gltf --time 1
differ simplemorph simplemorph_t1 "SimpleMorph --time 1 vs its stored weights"

# Mesh weights [0.5] on two primitives, and a texture (Khronos MorphPrimitivesTest): the same
# file with weights [0] (written here) must look different.
good morphprims MorphPrimitivesTest/MorphPrimitivesTest.gltf
textured morphprims
mkdir -p "$out/flat_morph"
python3 -c 'import json, sys
g = json.load(open(sys.argv[1]))
assert g["meshes"][0]["weights"] == [0.5]
g["meshes"][0]["weights"] = [0]
json.dump(g, open(sys.argv[2], "w"))' "$data/MorphPrimitivesTest/MorphPrimitivesTest.gltf" "$out/flat_morph/MorphPrimitivesTest.gltf"
cp "$data/MorphPrimitivesTest/MorphPrimitivesTest.bin" "$data/MorphPrimitivesTest/uv_texture.jpg" "$out/flat_morph/"
check "MorphPrimitivesTest: the weights-0 copy was made" "! cmp -s '$data/MorphPrimitivesTest/MorphPrimitivesTest.gltf' '$out/flat_morph/MorphPrimitivesTest.gltf'"
"$toonkit" render "$out/flat_morph/MorphPrimitivesTest.gltf" -o "$out/morphprims_w0.png" "${size[@]}" 2> "$out/morphprims_w0.err"
check "MorphPrimitivesTest with weights 0 renders" "[[ $? == 0 ]]"
differ morphprims morphprims_w0 "MorphPrimitivesTest weights 0.5 vs 0"

# Skins (Khronos SimpleSkin; a skinned, animated cylinder exported by Blender's glTF add-on).
good skin SimpleSkin/simple_skin.gltf
good skin_t1 SimpleSkin/simple_skin.gltf --time 1
differ skin skin_t1 "SimpleSkin --time 1 vs the rest pose"
good cylinder blender_io_skinned_cylinder/03_skinned_cylinder.gltf
good cylinder_t0 blender_io_skinned_cylinder/03_skinned_cylinder.gltf --time 0
good cylinder_t1 blender_io_skinned_cylinder/03_skinned_cylinder.gltf --time 1
differ cylinder_t0 cylinder_t1 "03_skinned_cylinder --time 0 vs --time 1"

# A skinned and textured character (the Khronos Fox, as Bevy keeps it): no NORMAL, so flat
# normals with a note; its texture used; its named animations pose it, each differently.
good fox Fox/Fox.glb
# Its texture is a few flat colours, so "textured" is judged against the same file without
# its baseColorTexture (written here): the two must differ.
mkdir -p "$out/fox_untextured"
python3 -c 'import json, struct, sys
d = open(sys.argv[1], "rb").read()
n = struct.unpack_from("<I", d, 12)[0]
g = json.loads(d[20:20 + n])
del g["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
j = json.dumps(g).encode()
j += b" " * (-len(j) % 4)
rest = d[20 + n:]
open(sys.argv[2], "wb").write(struct.pack("<4sII", b"glTF", 2, 20 + len(j) + len(rest)) +
                              struct.pack("<I4s", len(j), b"JSON") + j + rest)' \
  "$data/Fox/Fox.glb" "$out/fox_untextured/Fox.glb"
"$toonkit" render "$out/fox_untextured/Fox.glb" -o "$out/fox_untextured.png" "${size[@]}" 2> "$out/fox_untextured.err"
check "Fox without its texture renders" "[[ $? == 0 ]]"
differ fox fox_untextured "Fox with its base colour texture vs without"
warns fox 'mipmapped minFilter' "its sampler's mipmaps"
check "fox: no warning that its base colour texture is unused" "! grep -qi 'baseColorTexture.*not used\|textures are not used:.*baseColor' '$out/fox.err'"
check "fox: a note says it has no NORMAL" "grep -q \"no NORMAL\" '$out/fox.err'"
check "fox: a note names its three animations" "grep -q '3 animation' '$out/fox.err'"
good fox_walk Fox/Fox.glb --time 0.5 --animation Walk
good fox_run Fox/Fox.glb --time 0.5 --animation Run
differ fox fox_walk "Fox Walk at 0.5 s vs its stored pose"
differ fox_walk fox_run "Fox Walk vs Run at 0.5 s"
render fox_nosuch Fox/Fox.glb --time 0.5 --animation Trot
check "fox: an animation it does not have is refused by name (exit $status)" \
  "[[ $status != 0 ]] && grep -q 'Trot' '$out/fox_nosuch.err' && [[ ! -e '$out/fox_nosuch.png' ]]"

# Textures in three containers (Khronos BoxTextured): used in each. The .glb (bufferView
# image) and data-URI copies have the same sampler and must agree; the .gltf's own sampler is
# mirrored repeat × clamp, where the others repeat, and its uv leave [0, 1]: it must differ.
good box BoxTextured/BoxTextured.gltf
good box_glb BoxTextured-Binary/BoxTextured.glb
good box_embedded BoxTextured-Embedded/BoxTextured.gltf
for n in box box_glb box_embedded; do
  textured $n
  warns $n 'mipmapped minFilter' "its sampler's mipmaps (NEAREST_MIPMAP_LINEAR)"
done
same box_glb box_embedded "BoxTextured .glb vs data URIs"
differ box box_glb "BoxTextured mirrored-repeat sampler vs repeat"

# Compressed meshes as glTF-Transform writes them: EXT_meshopt_compression (BoxMeshopt, .gltf
# and .glb the same) and KHR_draco_mesh_compression with KHR_mesh_quantization (DenseSphere),
# decoded, not refused, and not called unused.
good meshopt BoxMeshopt/BoxMeshopt.gltf
good meshopt_glb BoxMeshopt/BoxMeshopt.glb
same meshopt meshopt_glb "BoxMeshopt .gltf vs .glb"
good dense DenseSphere/DenseSphere.glb
for n in meshopt meshopt_glb dense; do
  check "$n: no warning that its compression extension is unused" \
    "! grep -qiE 'extension (EXT_meshopt_compression|KHR_draco_mesh_compression|KHR_mesh_quantization) is not used' '$out/$n.err'"
done

# A material extension and textures (Khronos ClearCoatTest).
good clearcoat ClearCoatTest/ClearCoatTest.gltf
warns clearcoat 'KHR_materials_clearcoat' "KHR_materials_clearcoat"
warns clearcoat 'normal, occlusion, emissive and metallicRoughness textures are not used' "unused textures"
warns clearcoat 'alphaMode MASK and BLEND' "alphaMode BLEND"
check "clearcoat: each unused feature is warned about once" \
  "[[ \$(grep -c 'KHR_materials_clearcoat' '$out/clearcoat.err') == 1 && \$(grep -ci 'warning:.*textures are not used' '$out/clearcoat.err') == 1 ]]"

# Perspective and orthographic cameras (Khronos Cameras, as assimp keeps it).
good cam0 Cameras/Cameras.gltf --camera 0
good cam1 Cameras/Cameras.gltf --camera 1
check "cam1: stderr says the camera is orthographic" "grep -q 'orthographic' '$out/cam1.err'"
check "cam0: stderr says the camera is perspective" "grep -q 'perspective' '$out/cam0.err'"
differ cam0 cam1 "Cameras --camera 0 (perspective) vs --camera 1 (orthographic)"

# Broken on purpose (assimp's tests): a non-finite position, an index past the vertices.
bad infinites BoxWithInfinites/BoxWithInfinites.glb
bad index_range IndexOutOfRange/IndexOutOfRange.gltf

# Points only, line strip only (glTF-Asset-Generator): nothing toonkit draws. Either refused
# by name with nothing written, or rendered with a warning that names points / lines.
for pair in "points Mesh_PrimitiveMode/Mesh_PrimitiveMode_00.gltf point" \
            "lines Mesh_PrimitiveMode/Mesh_PrimitiveMode_03.gltf line"; do
  set -- $pair
  render "$1" "$2"
  if [[ $status == 0 ]]; then
    warns "$1" "$3" "$3s"
  else
    check "$1: exit 1 when refused (got $status)" "[[ $status == 1 ]]"
    check "$1: the refusal is one line naming the file" \
      "[[ \$(wc -l < '$out/$1.err') == 1 ]] && grep -qF '$(basename "$2")' '$out/$1.err'"
    check "$1: no output written" "[[ ! -e '$out/$1.png' ]]"
  fi
done

echo "third_party: $passes passed, $fails failed"
[[ $fails == 0 ]]
