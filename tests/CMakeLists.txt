find_package(GTest REQUIRED)
add_executable(toonkit_tests
  unit/model_test.cpp
  unit/material_test.cpp
  unit/gltf_test.cpp
  unit/gltf_content_test.cpp
  unit/raster_test.cpp
  unit/cluster_test.cpp
  unit/compare_test.cpp
  unit/pov_export_test.cpp
  unit/blender_export_test.cpp
  unit/fuzz_regression_test.cpp
  unit/parameter_text_test.cpp
  unit/subprocess_test.cpp
  unit/validate_test.cpp
  unit/text_test.cpp
  unit/sandbox_test.cpp
  unit/plan_test.cpp
  unit/primitives_test.cpp
  unit/image_io_test.cpp
  unit/seam_test.cpp
  unit/texture_test.cpp
  unit/threadpool_test.cpp
  unit/local_order_test.cpp
)
target_link_libraries(toonkit_tests PRIVATE toonkit_core GTest::gtest_main)
# The meshopt tests compress their files with meshoptimizer's own encoders.
find_package(meshoptimizer CONFIG QUIET)
if(meshoptimizer_FOUND)
  target_link_libraries(toonkit_tests PRIVATE meshoptimizer::meshoptimizer)
endif()
target_compile_definitions(toonkit_tests PRIVATE TOONKIT_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_include_directories(toonkit_tests PRIVATE unit)
include(GoogleTest)
if(TOONKIT_SANITIZE)
  # The tests that dlopen() libtoonkit_oiio.so load OpenImageIO's ~260 libraries into the test
  # process, whose thread-local blocks then outgrow the main thread's first vector of them.
  # Debian 12's libasan (GCC 12) keeps its own record of those blocks through its
  # __tls_get_addr interceptor, and its leak check read a stale entry of it at exit and crashed
  # (ImageIo.OtherFormatsGoThroughTheModuleFromFilesAndMemory, 2026-12-25, after a change that
  # only moved the binary's layout). Without the interceptor the leak check does not scan
  # dynamic thread-local blocks: it can report more, never less.
  gtest_discover_tests(toonkit_tests PROPERTIES ENVIRONMENT "ASAN_OPTIONS=intercept_tls_get_addr=0")
else()
  gtest_discover_tests(toonkit_tests)
endif()

# --- structure: src/toonkit's folders are layers (src/toonkit/CMakeLists.txt) -------------
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(LAYERING ${CMAKE_CURRENT_SOURCE_DIR}/layering.py)
set(LAYERING_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data/layering)
add_test(NAME layering COMMAND Python3::Interpreter ${LAYERING} ${CMAKE_BINARY_DIR}/layers.txt
  ${CMAKE_SOURCE_DIR}/src/toonkit)
# The check itself refuses what it should: an upward include, a cycle, an undeclared folder.
foreach(bad layers cycle missing)
  add_test(NAME layering.refuses_${bad} COMMAND Python3::Interpreter ${LAYERING} ${LAYERING_DATA}/${bad}.txt
    ${LAYERING_DATA}/src)
endforeach()
# (A pass regular expression replaces the exit status: each must print its own refusal.)
set_tests_properties(layering.refuses_layers PROPERTIES PASS_REGULAR_EXPRESSION "util/a.h:4: util/ includes toonkit/scene/")
set_tests_properties(layering.refuses_cycle PROPERTIES PASS_REGULAR_EXPRESSION "cycle: util -> scene -> util")
set_tests_properties(layering.refuses_missing PROPERTIES PASS_REGULAR_EXPRESSION "src/scene: a folder of src/toonkit that is not a layer")

# --- style: clang-format over the whole tree (tools/check-format.sh) ------------------------
# On: the whole tree is formatted (tools/check-format.sh --fix formats it).
option(TOONKIT_CHECK_FORMAT "Check that every C++ file is formatted as .clang-format says" ON)
if(TOONKIT_CHECK_FORMAT)
  add_test(NAME format COMMAND ${CMAKE_SOURCE_DIR}/tools/check-format.sh)
  set_tests_properties(format PROPERTIES SKIP_RETURN_CODE 77)
endif()

# --- end to end: golden renders -------------------------------------------------------
set(ASSETS ${CMAKE_SOURCE_DIR}/assets)
set(GOLDEN ${CMAKE_CURRENT_SOURCE_DIR}/golden)
set(MATS ${CMAKE_CURRENT_SOURCE_DIR}/data/materials)
function(toonkit_golden name)
  add_test(NAME golden.${name}
    COMMAND ${GOLDEN}/run_case.sh $<TARGET_FILE:toonkit> ${GOLDEN}/${name} ${CMAKE_CURRENT_BINARY_DIR}/golden/${name} -- ${ARGN})
endfunction()
toonkit_golden(sphere_ground ${ASSETS}/sphere_ground.gltf --width 320 --height 240
  --material Ball=${ASSETS}/materials/ball.json --material Ground=${ASSETS}/materials/ground.json)
toonkit_golden(lowpoly_seed_outline ${ASSETS}/lowpoly.gltf --width 320 --height 240
  --material ${MATS}/toon_full.mat)
toonkit_golden(scales_defaults ${ASSETS}/scales.gltf --width 320 --height 240)
toonkit_golden(scales_supersampled ${ASSETS}/scales.gltf --width 320 --height 240 --samples 4
  --material Toon=${MATS}/flat.json --material Ring=${MATS}/nested.json --background 0.2,0.25,0.3)

# --- end to end: the command line refuses bad input cleanly ----------------------------
set(EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.sh)
set(CLI_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli)
file(MAKE_DIRECTORY ${CLI_OUT})
function(toonkit_cli name exit regex output)
  add_test(NAME cli.${name} COMMAND ${EXPECT} ${exit} ${regex} ${output} -- $<TARGET_FILE:toonkit> ${ARGN})
endfunction()
set(SG ${ASSETS}/sphere_ground.gltf)
toonkit_cli(missing_scene 1 "nope.gltf: no such file" ${CLI_OUT}/a.png render ${CLI_OUT}/nope.gltf -o ${CLI_OUT}/a.png)
toonkit_cli(zero_width 2 "--width" ${CLI_OUT}/b.png render ${SG} --width 0 -o ${CLI_OUT}/b.png)
toonkit_cli(negative_height 2 "--height" ${CLI_OUT}/b.png render ${SG} --height -3 -o ${CLI_OUT}/b.png)
toonkit_cli(non_numeric_width 2 "--width" ${CLI_OUT}/b.png render ${SG} --width wide -o ${CLI_OUT}/b.png)
toonkit_cli(absurd_size 2 "cap of 16384" ${CLI_OUT}/b.png render ${SG} --width 100000 --height 100000 -o ${CLI_OUT}/b.png)
toonkit_cli(unknown_option 2 "--frobnicate" ${CLI_OUT}/b.png render ${SG} --frobnicate -o ${CLI_OUT}/b.png)
toonkit_cli(bad_samples 2 "--samples" ${CLI_OUT}/b.png render ${SG} --samples 3 -o ${CLI_OUT}/b.png)
toonkit_cli(unknown_material_name 2 "no material named \"Nope\"" ${CLI_OUT}/b.png render ${SG} --material Nope=${MATS}/flat.json -o ${CLI_OUT}/b.png)
toonkit_cli(nan_material 1 "nan.mat.*finite" ${CLI_OUT}/b.png render ${SG} --material ${MATS}/nan.mat -o ${CLI_OUT}/b.png)
toonkit_cli(empty_material 1 "empty.mat" ${CLI_OUT}/b.png render ${SG} --material ${MATS}/empty.mat -o ${CLI_OUT}/b.png)
toonkit_cli(other_shader 1 "other_shader.mat.*not an HBToon material" ${CLI_OUT}/b.png render ${SG} --material ${MATS}/other_shader.mat -o ${CLI_OUT}/b.png)
toonkit_cli(bad_output_format 2 "unsupported output format" ${CLI_OUT}/b.jpg2 render ${SG} -o ${CLI_OUT}/b.jpg2)
toonkit_cli(bad_background 2 "--background" ${CLI_OUT}/b.png render ${SG} --background 1,2 -o ${CLI_OUT}/b.png)
toonkit_cli(diff_missing 2 "nope.png" - diff ${CLI_OUT}/nope.png ${CLI_OUT}/nope2.png)
toonkit_cli(no_subcommand 2 "subcommand" - )
# --version names the x86-64 level the build is for (TOONKIT_ARCH, the top CMakeLists.txt).
add_test(NAME cli.version_names_the_build_level COMMAND $<TARGET_FILE:toonkit> --version)
set_tests_properties(cli.version_names_the_build_level PROPERTIES
  PASS_REGULAR_EXPRESSION "^toonkit [0-9.]+ \\(built for x86-64(-v[234])?\\)")
# Out of memory (300 MB of address space for a 16384 × 8192 frame) is the one-line error, not
# a crash, and writes nothing. Not under the sanitizers, which reserve terabytes of address
# space for their shadow memory.
if(NOT TOONKIT_SANITIZE)
  add_test(NAME cli.out_of_memory COMMAND ${EXPECT} 1 "toonkit render: out of memory" ${CLI_OUT}/oom.png --
    sh -c "ulimit -v 300000 && exec \"$0\" \"$@\"" $<TARGET_FILE:toonkit> render ${SG}
    --width 16384 --height 8192 --threads 2 -o ${CLI_OUT}/oom.png)
endif()
set(BAD ${CMAKE_CURRENT_SOURCE_DIR}/data/bad)
toonkit_cli(gltf_truncated 1 "truncated.gltf: cannot load glTF" ${CLI_OUT}/c.png render ${BAD}/truncated.gltf -o ${CLI_OUT}/c.png)
toonkit_cli(gltf_cycle 1 "cycle.gltf: .*cycle" ${CLI_OUT}/c.png render ${BAD}/cycle.gltf -o ${CLI_OUT}/c.png)
toonkit_cli(gltf_missing_buffer 1 "missing_buffer.gltf: .*missing.bin" ${CLI_OUT}/c.png render ${BAD}/missing_buffer.gltf -o ${CLI_OUT}/c.png)
toonkit_cli(gltf_instancing_bomb 1 "instancing_bomb.gltf: .*more than 1000000 nodes" ${CLI_OUT}/c.png render ${BAD}/instancing_bomb.gltf -o ${CLI_OUT}/c.png)
toonkit_cli(existing_output_survives 1 "nan.mat" ${GOLDEN}/sphere_ground/ref.png render ${SG} --material ${MATS}/nan.mat -o ${GOLDEN}/sphere_ground/ref.png)
toonkit_cli(export_pov_bad_material 1 "nan.mat" ${CLI_OUT}/d.pov export pov ${SG} --material ${MATS}/nan.mat -o ${CLI_OUT}/d.pov)
toonkit_cli(validate_unknown_renderer 2 "unknown renderer 'maya'" - validate ${SG} --renderers toonkit,maya --report ${CLI_OUT}/v)
toonkit_cli(convert_missing_input 1 "nope.mat: no such file" - convert ${CLI_OUT}/nope.mat -o ${CLI_OUT}/conv)

# PNGs go through libpng: rendering and diffing them loads no OpenImageIO (issue 18). Other
# formats need the module, and without it the error names the format and the module.
set(NO_OIIO ${CMAKE_CURRENT_SOURCE_DIR}/cli/no_oiio.sh)
add_test(NAME cli.png_render_without_oiio COMMAND ${NO_OIIO} -- $<TARGET_FILE:toonkit> render ${SG}
  --width 64 --height 48 -o ${CLI_OUT}/no_oiio.png)
add_test(NAME cli.png_diff_without_oiio COMMAND ${NO_OIIO} -- $<TARGET_FILE:toonkit> diff
  ${GOLDEN}/sphere_ground/ref.png ${GOLDEN}/sphere_ground/ref.png)
toonkit_cli(oiio_module_missing 1 "missing.exr: EXR images need toonkit's OpenImageIO module: .*nope/libtoonkit_oiio.so"
  ${CLI_OUT}/missing.exr render ${SG} --width 64 --height 48 -o ${CLI_OUT}/missing.exr)
set_tests_properties(cli.oiio_module_missing PROPERTIES ENVIRONMENT
  "TOONKIT_OIIO_MODULE=${CLI_OUT}/nope/libtoonkit_oiio.so")

# --stats is one JSON object on stdout (built with nlohmann::json), the pass counters named for
# what they count.
add_test(NAME cli.stats_json COMMAND $<TARGET_FILE:toonkit> render ${SG} --width 64 --height 48 --stats
  -o ${CLI_OUT}/stats.png)
set_tests_properties(cli.stats_json PROPERTIES PASS_REGULAR_EXPRESSION
  "{\"load_ms\":[0-9.]+,\"render_ms\":[0-9.]+,.*\"shadow_triangles_set_up\":[0-9]+,.*\"main_triangles_in\":4994,.*\"main_phases_ms\":\\[[0-9.]+,[0-9.]+,[0-9.]+\\]}")

# --- end to end: the external renderers agree with toonkit ----------------------------
set(E2E ${CMAKE_CURRENT_SOURCE_DIR}/e2e/external.sh)
function(toonkit_external renderer name)
  add_test(NAME ${renderer}.${name}
    COMMAND ${E2E} ${renderer} $<TARGET_FILE:toonkit> ${CMAKE_CURRENT_BINARY_DIR}/${renderer}/${name}
            ${CMAKE_SOURCE_DIR}/thresholds/${renderer}.json -- ${ARGN})
  set_tests_properties(${renderer}.${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endfunction()
set(SCENE_SG ${ASSETS}/sphere_ground.gltf --width 320 --height 240
  --material Ball=${ASSETS}/materials/ball.json --material Ground=${ASSETS}/materials/ground.json)
toonkit_external(pov sphere_ground ${SCENE_SG})
toonkit_external(pov lowpoly ${ASSETS}/lowpoly.gltf --width 320 --height 240 --material ${MATS}/toon_full.mat)
toonkit_external(pov scales ${ASSETS}/scales.gltf --width 320 --height 240
  --material Toon=${MATS}/toon_full.mat --material Ring=${MATS}/nested.json)
# Issue #17: two smooth spheres from half the usual distance (per-point highlights, HBToon's
# unnormalised normals), at 1920x1080 for POV-Ray (about 30 s) and 480x480 for Blender.
set(SCENE_CLOSE ${ASSETS}/close_spheres.gltf --material CloseSharp=${ASSETS}/materials/close_sharp.json
  --material CloseSoft=${ASSETS}/materials/close_soft.json --material Ground=${ASSETS}/materials/ground.json)
toonkit_external(pov close_spheres_1080p ${SCENE_CLOSE} --width 1920 --height 1080)

# hbtoon.inc on its own, in a hand-written scene
add_test(NAME pov.include_standalone
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/pov_include.sh ${CMAKE_SOURCE_DIR}/pov_templates/hbtoon.inc
          ${CMAKE_CURRENT_SOURCE_DIR}/e2e/hand_written.pov ${CMAKE_CURRENT_BINARY_DIR}/pov/include)
set_tests_properties(pov.include_standalone PROPERTIES SKIP_RETURN_CODE 77)
# hbtoon.inc's per-point highlight against the model evaluated analytically (issue #17)
add_test(NAME pov.include_exact_highlight
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/pov_exact_highlight.sh $<TARGET_FILE:toonkit>
          ${CMAKE_SOURCE_DIR}/pov_templates/hbtoon.inc ${CMAKE_SOURCE_DIR}/thresholds/pov.json
          ${CMAKE_CURRENT_BINARY_DIR}/pov/exact_highlight)
set_tests_properties(pov.include_exact_highlight PROPERTIES SKIP_RETURN_CODE 77)

toonkit_external(blender sphere_ground ${SCENE_SG})
toonkit_external(blender lowpoly ${ASSETS}/lowpoly.gltf --width 320 --height 240 --material ${MATS}/toon_full.mat)
toonkit_external(blender scales ${ASSETS}/scales.gltf --width 320 --height 240
  --material Toon=${MATS}/toon_full.mat --material Ring=${MATS}/nested.json)
toonkit_external(blender close_spheres ${SCENE_CLOSE} --width 480 --height 480)
# The saved .blend holds the HBToon group, its inputs drive the render, and the outline hull
# is live (its modifier follows _OutlineSize).
add_test(NAME blender.saved_blend_group_drives_render
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/blender_blend.sh $<TARGET_FILE:toonkit>
          ${CMAKE_CURRENT_BINARY_DIR}/blender/blend ${CMAKE_CURRENT_SOURCE_DIR}/e2e/check_blend.py --
          ${SG} --material Ball=${ASSETS}/materials/ball.json --material Ground=${ASSETS}/materials/ground.json)
set_tests_properties(blender.saved_blend_group_drives_render PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# --- end to end: the pipeline commands ---------------------------------------------------
add_test(NAME pipeline.convert
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/convert.sh $<TARGET_FILE:toonkit> ${CMAKE_CURRENT_SOURCE_DIR}/data/convert_batch
          ${CMAKE_CURRENT_BINARY_DIR}/pipeline/convert ${CMAKE_SOURCE_DIR}/../shared/unity_materials)
set_tests_properties(pipeline.convert PROPERTIES TIMEOUT 300)
add_test(NAME pipeline.validate
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/validate.sh $<TARGET_FILE:toonkit> ${CMAKE_CURRENT_BINARY_DIR}/pipeline/validate
          -- ${SCENE_SG})
set_tests_properties(pipeline.validate PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_test(NAME pipeline.validate_close_spheres
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/validate_pass.sh $<TARGET_FILE:toonkit>
          ${CMAKE_CURRENT_BINARY_DIR}/pipeline/validate_close -- ${SCENE_CLOSE} --width 320 --height 240)
set_tests_properties(pipeline.validate_close_spheres PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
# Blender's own UV sphere as its glTF exporter writes it, put in a local order at load: the
# reordered mesh is what both exporters write, and all three renderers still agree.
add_test(NAME pipeline.validate_blender_written
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/validate_pass.sh $<TARGET_FILE:toonkit>
          ${CMAKE_CURRENT_BINARY_DIR}/pipeline/validate_blender_written --
          ${CMAKE_CURRENT_SOURCE_DIR}/data/exporters/blender_uv_sphere_128x64.glb
          --material Ball=${ASSETS}/materials/ball.json --material Ground=${ASSETS}/materials/ground.json
          --width 480 --height 270)
set_tests_properties(pipeline.validate_blender_written PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
# A skinned, textured character someone else made (the Khronos Fox, tests/data/third_party),
# posed by its Walk animation, with a toon material whose smooth screen-space outline closes
# its flat-shaded faces: all three renderers agree.
add_test(NAME pipeline.validate_fox
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/validate_pass.sh $<TARGET_FILE:toonkit>
          ${CMAKE_CURRENT_BINARY_DIR}/pipeline/validate_fox --
          ${CMAKE_CURRENT_SOURCE_DIR}/data/third_party/Fox/Fox.glb --time 0.5 --animation Walk
          --material fox_material=${CMAKE_CURRENT_SOURCE_DIR}/data/materials/fox_toon.json
          --width 320 --height 240)
set_tests_properties(pipeline.validate_fox PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# --- the bundled glTF files pass the Khronos glTF-Validator (npm package gltf-validator) ----
add_test(NAME assets.gltf_validator
  COMMAND sh -c "if [ -d '${CMAKE_BINARY_DIR}/npm/node_modules/gltf-validator' ] && command -v node >/dev/null; then NODE_PATH='${CMAKE_BINARY_DIR}/npm/node_modules' node '${CMAKE_SOURCE_DIR}/tools/validate_gltf.js' ${ASSETS}/sphere_ground.gltf ${ASSETS}/lowpoly.gltf ${ASSETS}/scales.gltf; else echo 'SKIPPED: gltf-validator is not installed (npm install --prefix build/npm gltf-validator)'; exit 77; fi")
set_tests_properties(assets.gltf_validator PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME exporters.gltf_validator
  COMMAND sh -c "if [ -d '${CMAKE_BINARY_DIR}/npm/node_modules/gltf-validator' ] && command -v node >/dev/null; then NODE_PATH='${CMAKE_BINARY_DIR}/npm/node_modules' node '${CMAKE_SOURCE_DIR}/tools/validate_gltf.js' ${CMAKE_CURRENT_SOURCE_DIR}/data/exporters/blender_uv_sphere_128x64.glb; else echo 'SKIPPED: gltf-validator is not installed (npm install --prefix build/npm gltf-validator)'; exit 77; fi")
set_tests_properties(exporters.gltf_validator PROPERTIES SKIP_RETURN_CODE 77)

# --- the outline options (hard-edged cube closed by smooth normals, world and screen widths) ---
set(SCENE_OUTLINES ${ASSETS}/outlines.gltf --width 320 --height 240
  --material CubeSmooth=${ASSETS}/materials/outline_cube_smooth.json
  --material WorldWidth=${ASSETS}/materials/outline_world_width.json
  --material ScreenWidth=${ASSETS}/materials/outline_screen_width.json)
toonkit_golden(outline_modes ${SCENE_OUTLINES})
toonkit_external(pov outline_modes ${SCENE_OUTLINES})
toonkit_external(blender outline_modes ${SCENE_OUTLINES})

# --- issue 13: hostile names through every step, run by the real Blender and POV-Ray ---------
add_test(NAME pipeline.hostile_names
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/security/hostile.sh $<TARGET_FILE:toonkit> ${CMAKE_CURRENT_BINARY_DIR}/pipeline/hostile)
set_tests_properties(pipeline.hostile_names PROPERTIES TIMEOUT 900)
# --- issue 15: posed skins, animation time and orthographic cameras, on generated scenes --------
add_executable(toonkit_gen_test_scenes gen_content.cpp)
target_link_libraries(toonkit_gen_test_scenes PRIVATE toonkit_core)
target_include_directories(toonkit_gen_test_scenes PRIVATE unit)
set(CONTENT ${CMAKE_CURRENT_BINARY_DIR}/content)
add_test(NAME content.generate COMMAND toonkit_gen_test_scenes ${CONTENT})
set_tests_properties(content.generate PROPERTIES FIXTURES_SETUP content)
set(SCENE_SKINNED ${CONTENT}/skinned_animated.gltf --width 320 --height 240 --time 1 --animation Bend
  --material Toon=${MATS}/toon_full.mat)
set(SCENE_ORTHO ${CONTENT}/ortho.gltf --width 320 --height 240 --material Toon=${ASSETS}/materials/ball.json)
toonkit_golden(skinned_posed ${SCENE_SKINNED})
toonkit_golden(ortho_camera ${SCENE_ORTHO})
toonkit_external(pov skinned_posed ${SCENE_SKINNED})
toonkit_external(blender skinned_posed ${SCENE_SKINNED})
# With flat.json's shadow band the column's lit side lies just behind the outline hull's
# front faces: POV-Ray, which saw through those faces, hit the hull's back faces there (dots
# in the outline colour, region bias 1.16/255). Only the faces toonkit draws are exported now.
toonkit_external(pov skinned_posed_flat_band ${CONTENT}/skinned_animated.gltf --width 320 --height 240 --time 1
  --animation Bend --material Toon=${MATS}/flat.json)
set_tests_properties(pov.skinned_posed_flat_band PROPERTIES FIXTURES_REQUIRED content)
toonkit_external(pov ortho_camera ${SCENE_ORTHO})
toonkit_external(blender ortho_camera ${SCENE_ORTHO})
set_tests_properties(golden.skinned_posed golden.ortho_camera pov.skinned_posed blender.skinned_posed
  pov.ortho_camera blender.ortho_camera PROPERTIES FIXTURES_REQUIRED content)
# Issue 16: textured quads (every wrap mode, file / data URI / bufferView images,
# KHR_texture_transform, a second uv set) and a textured, outlined ball casting a shadow.
set(SCENE_TEXTURED ${CONTENT}/textured.gltf --width 480 --height 320
  --material Ball=${MATS}/textured_ball.json --material ${MATS}/textured_quads.json)
toonkit_golden(textured ${SCENE_TEXTURED})
set_tests_properties(golden.textured PROPERTIES FIXTURES_REQUIRED content)
toonkit_cli(texture_missing 1 "nope.png: no such file .the texture of .*missing_texture.json: _MainTex" ${CLI_OUT}/e.png
  render ${SG} --material ${CMAKE_CURRENT_SOURCE_DIR}/data/materials/missing_texture.json -o ${CLI_OUT}/e.png)
set(UNITY_MATS ${CMAKE_CURRENT_SOURCE_DIR}/data/unity_project/Assets/Materials)
add_test(NAME cli.convert_copies_textures COMMAND sh -c "rm -rf '${CLI_OUT}/conv16' && \
  '$<TARGET_FILE:toonkit>' convert '${UNITY_MATS}/x.mat' -o '${CLI_OUT}/conv16' && \
  cmp '${UNITY_MATS}/../Textures/checker.png' '${CLI_OUT}/conv16/textures/checker.png' && \
  grep -q '\"path\": \"../textures/checker.png\"' '${CLI_OUT}/conv16/json/CheckerToon.json' && \
  '$<TARGET_FILE:toonkit>' render '${SG}' --material '${CLI_OUT}/conv16/json/CheckerToon.json' \
    --width 32 --height 24 -o '${CLI_OUT}/conv16/r.png'")
# --- issue #16: albedo textures, all three renderers agreeing -------------------------------
# Scenes written by e2e/gen_textured.cpp: every wrap mode with uv outside [0, 1] (external,
# data-URI and bufferView images), KHR_texture_transform on a second uv set, shadows, outlines,
# specular and rim (textured_toon.json's _Color times the glTF texture). Blender at <= 256 px.
add_executable(toonkit_gen_textured_scenes e2e/gen_textured.cpp)
target_link_libraries(toonkit_gen_textured_scenes PRIVATE toonkit_core)
set(TEXTURED ${CMAKE_CURRENT_BINARY_DIR}/textured)
add_test(NAME textured.generate COMMAND toonkit_gen_textured_scenes ${TEXTURED})
set_tests_properties(textured.generate PROPERTIES FIXTURES_SETUP textured)
set(SCENE_TEX_WRAPS ${TEXTURED}/textured_wraps.gltf --material MirrorBall=${MATS}/textured_toon.json
  --material Ground=${MATS}/textured_ground.json)
set(SCENE_TEX_TRANSFORM ${TEXTURED}/textured_transform.gltf --material Ball=${MATS}/textured_toon.json
  --material Ground=${MATS}/textured_ground.json)
toonkit_external(pov textured_wraps ${SCENE_TEX_WRAPS} --width 320 --height 240)
toonkit_external(blender textured_wraps ${SCENE_TEX_WRAPS} --width 192 --height 144)
toonkit_external(pov textured_transform ${SCENE_TEX_TRANSFORM} --width 320 --height 240)
toonkit_external(blender textured_transform ${SCENE_TEX_TRANSFORM} --width 192 --height 144)
set(SCENE_TEX_MINIFIED ${TEXTURED}/textured_minified.gltf --material Ball=${MATS}/textured_toon.json
  --material Ground=${MATS}/textured_ground.json)
toonkit_external(pov textured_minified ${SCENE_TEX_MINIFIED} --width 160 --height 120)
toonkit_external(blender textured_minified ${SCENE_TEX_MINIFIED} --width 96 --height 72)
# A Unity project's material: _MainTex by guid through the .meta files, tiling and offset,
# mirror (wrapU 2) and clamp (wrapV 1) from the texture's importer, with outline and shadows.
set(SCENE_TEX_UNITY ${TEXTURED}/textured_minified.gltf
  --material Ball=${CMAKE_CURRENT_SOURCE_DIR}/data/unity_project/Assets/Materials/x.mat
  --material Ground=${MATS}/textured_ground.json)
toonkit_external(pov textured_unity ${SCENE_TEX_UNITY} --width 320 --height 240)
toonkit_external(blender textured_unity ${SCENE_TEX_UNITY} --width 192 --height 144)
# The saved .blend carries its textures: it renders with the files beside the script gone.
add_test(NAME blender.saved_blend_textured
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/blender_blend.sh $<TARGET_FILE:toonkit>
          ${CMAKE_CURRENT_BINARY_DIR}/blender/blend_textured ${CMAKE_CURRENT_SOURCE_DIR}/e2e/check_blend.py --
          ${SCENE_TEX_WRAPS})
set_tests_properties(blender.saved_blend_textured PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
set_tests_properties(pov.textured_wraps blender.textured_wraps pov.textured_transform
  blender.textured_transform pov.textured_minified blender.textured_minified
  pov.textured_unity blender.textured_unity blender.saved_blend_textured PROPERTIES FIXTURES_REQUIRED textured)
toonkit_cli(required_extension_named 1 "requires_basisu.gltf: the file requires the extension KHR_texture_basisu"
  ${CLI_OUT}/e.png render ${BAD}/requires_basisu.gltf -o ${CLI_OUT}/e.png)
toonkit_cli(points_only_named 1 "no triangle meshes to draw .1 primitive of points or lines, which toonkit does not draw: 'dots'"
  ${CLI_OUT}/e.png render ${BAD}/points_only.gltf -o ${CLI_OUT}/e.png)
toonkit_cli(unknown_camera 1 "--camera Nope: no camera of that name or index" ${CLI_OUT}/e.png
  render ${SG} --camera Nope -o ${CLI_OUT}/e.png)
toonkit_cli(time_without_animations 1 "--time 1.000000: the file has no animations" ${CLI_OUT}/e.png
  render ${SG} --time 1 -o ${CLI_OUT}/e.png)
toonkit_cli(animation_without_time 2 "--animation Bend needs --time" ${CLI_OUT}/e.png
  render ${SG} --animation Bend -o ${CLI_OUT}/e.png)
toonkit_cli(says_which_camera 0 "camera: camera 0 on node 2 'Camera' .perspective" -
  render ${SG} --width 64 --height 48 -o ${CLI_OUT}/camera.png)
# An orthographic camera keeps ymag; an xmag/ymag of another aspect than the image's is named.
toonkit_cli(other_scenes_named 0 "scenes other than the default one .scene 0. are not drawn: scene 1 'Alternate'" -
  render ${CMAKE_CURRENT_SOURCE_DIR}/data/content/two_scenes.gltf
  --width 32 --height 24 -o ${CLI_OUT}/two_scenes.png)
toonkit_cli(ortho_aspect_named 0 "xmag 2 is not used: its xmag/ymag is 1.333, the image's aspect 1. the view keeps ymag 1.5 and is 3 wide .render at 64×48" -
  render ${CONTENT}/ortho.gltf --width 64 --height 64 -o ${CLI_OUT}/ortho.png)
set_tests_properties(cli.ortho_aspect_named PROPERTIES FIXTURES_REQUIRED content)
# POV-Ray is given a scene whose name has a space, and renders with an alpha channel.
toonkit_cli(pov_render_path_with_spaces 0 "povray rendered .*box rendered.png" -
  export pov ${SG} --width 64 --height 48 -o "${CLI_OUT}/box scene.pov" --render "${CLI_OUT}/box rendered.png")
add_test(NAME content.gltf_validator
  COMMAND sh -c "if [ -d '${CMAKE_BINARY_DIR}/npm/node_modules/gltf-validator' ] && command -v node >/dev/null; then NODE_PATH='${CMAKE_BINARY_DIR}/npm/node_modules' node '${CMAKE_SOURCE_DIR}/tools/validate_gltf.js' ${CONTENT}/skinned_animated.gltf ${CONTENT}/ortho.gltf ${CONTENT}/textured.gltf; else echo 'SKIPPED: gltf-validator is not installed (npm install --prefix build/npm gltf-validator)'; exit 77; fi")
set_tests_properties(content.gltf_validator PROPERTIES SKIP_RETURN_CODE 77 FIXTURES_REQUIRED content)

# --- issue 19: validation plans (local --jobs, shards + merge, the cache), and through Slurm ---
set(PLANS ${CMAKE_CURRENT_SOURCE_DIR}/data/plans)
toonkit_cli(plan_unknown_key 1 "unknown_key.json: colour: unknown key" - validate --plan ${PLANS}/unknown_key.json --report ${CLI_OUT}/p)
toonkit_cli(plan_unknown_renderer 1 "unknown_renderer.json: renderers\\[1\\]: unknown renderer 'maya'" - validate --plan ${PLANS}/unknown_renderer.json --report ${CLI_OUT}/p)
toonkit_cli(plan_duplicate_case 1 "duplicate_case.json: .*case 1 .* is the same as case 0" - validate --plan ${PLANS}/duplicate_case.json --report ${CLI_OUT}/p)
toonkit_cli(plan_missing 1 "nope.json: no such file" - validate --plan ${CLI_OUT}/nope.json --report ${CLI_OUT}/p)
toonkit_cli(plan_bad_shard 2 "--shard 2/2" - validate --plan ${PLANS}/unknown_key.json --report ${CLI_OUT}/p --shard 2/2)
toonkit_cli(plan_jobs_needs_plan 2 "--jobs" - validate ${SG} --report ${CLI_OUT}/p --jobs 2)
toonkit_cli(plan_and_scene 2 "--plan: SCENE comes from the plan" - validate ${SG} --plan ${PLANS}/unknown_key.json --report ${CLI_OUT}/p)
toonkit_cli(plan_slurm_args_quote 2 "--slurm-args: unclosed single quote" - validate --plan ${PLANS}/ok.json --report ${CLI_OUT}/p --slurm --slurm-args "--partition='x")
toonkit_cli(report_merge_not_a_plan 1 "plan.json: no such file" - report merge ${CLI_OUT}/not_a_plan_report)
add_test(NAME pipeline.plan_jobs_shards_cache
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/plan.sh $<TARGET_FILE:toonkit> ${ASSETS} ${CMAKE_CURRENT_BINARY_DIR}/pipeline/plan ${CMAKE_SOURCE_DIR})
set_tests_properties(pipeline.plan_jobs_shards_cache PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_test(NAME pipeline.plan_slurm
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_plan.sh $<TARGET_FILE:toonkit> ${ASSETS} ${CMAKE_CURRENT_BINARY_DIR}/pipeline/slurm)
set_tests_properties(pipeline.plan_slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
toonkit_cli(plan_slurm_jobs 2 "--jobs and --slurm" - validate --plan ${PLANS}/ok.json --report ${CLI_OUT}/p --slurm --jobs 2)
# A case's --time reaches its validate: the scene has no animation, so that case (only) fails, with the reason.
toonkit_cli(plan_case_options_reach_validate 1 "\\[[12]/2\\] FAILURE .*--time 1.000000: the file has no animations" -
  validate --plan ${PLANS}/time_no_animation.json --report ${CLI_OUT}/plan_time --jobs 2)
# Real third-party glTF files (issue #15; origins and licences in data/third_party/README.md).
add_test(NAME pipeline.third_party
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/third_party.sh $<TARGET_FILE:toonkit>
          ${CMAKE_CURRENT_SOURCE_DIR}/data/third_party ${CMAKE_CURRENT_BINARY_DIR}/pipeline/third_party)
set_tests_properties(pipeline.third_party PROPERTIES TIMEOUT 300)
