# Bundled scenes, authored by a program at build time (reproducible; nothing binary is
# committed). synthreg_author_scenes depends on no synthreg library: only nlohmann_json
# (the glTF JSON) and stb_image_write (PNG textures), both Debian packages
# (nlohmann-json3-dev, libstb-dev).

find_path(SYNTHREG_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb)
find_library(SYNTHREG_STB_LIBRARY stb)
if(NOT SYNTHREG_STB_INCLUDE_DIR OR NOT SYNTHREG_STB_LIBRARY)
  message(FATAL_ERROR "stb_image_write not found: install libstb-dev (needed to author the bundled scenes)")
endif()

add_executable(synthreg_author_scenes
  author_scenes.cpp
  gltf_document.cpp
  image.cpp
  mesh.cpp
  objects.cpp
  random.cpp
  textures.cpp
  room.cpp
  room_textures.cpp
  tabletop.cpp
  street.cpp)
target_include_directories(synthreg_author_scenes SYSTEM PRIVATE ${SYNTHREG_STB_INCLUDE_DIR})
target_link_libraries(synthreg_author_scenes PRIVATE nlohmann_json::nlohmann_json ${SYNTHREG_STB_LIBRARY})
synthreg_warnings(synthreg_author_scenes)

# Every file the program writes. The program checks this list (--expect) and fails the build
# if it writes anything else or misses something, so the list cannot drift from the code.
set(SYNTHREG_SCENE_FILES
  room.gltf room.bin
  room_beach_ball.png room_beech.png room_birch.png room_cardboard.png room_checker.png
  room_clock_face.png room_cushion_twill.png room_floor_oak.png room_globe.png room_leaves.png
  room_paint.png room_painting_blocks.png room_painting_landscape.png room_porcelain.png
  room_poster_rings.png room_poster_waves.png room_rug.png room_sofa_twill.png
  room_wallpaper_floral.png room_wallpaper_lattice.png room_walnut.png room_window_view.png
  tabletop.gltf tabletop.bin
  tabletop_beach_ball.png tabletop_can_label.png tabletop_cereal_label.png tabletop_checker.png
  tabletop_doughnut.png tabletop_gingham.png tabletop_mug_bands.png tabletop_oak.png
  tabletop_party_hat.png
  street.gltf street.bin
  street_asphalt.png street_bark.png street_brick.png street_gravel.png street_leaves.png
  street_paving.png street_plaster.png)

set(SYNTHREG_SCENES_DIR ${PROJECT_BINARY_DIR}/scenes)
set(SYNTHREG_SCENES_DIR ${SYNTHREG_SCENES_DIR} PARENT_SCOPE)  # for tests and tools
list(TRANSFORM SYNTHREG_SCENE_FILES PREPEND ${SYNTHREG_SCENES_DIR}/ OUTPUT_VARIABLE _synthreg_scene_outputs)

add_custom_command(
  OUTPUT ${_synthreg_scene_outputs}
  COMMAND synthreg_author_scenes ${SYNTHREG_SCENES_DIR} --expect ${SYNTHREG_SCENE_FILES}
  DEPENDS synthreg_author_scenes
  COMMENT "Authoring the bundled scenes (room, tabletop, street) in ${SYNTHREG_SCENES_DIR}"
  VERBATIM)
add_custom_target(synthreg_scenes ALL DEPENDS ${_synthreg_scene_outputs})

# Only the generated files; the build tree's own files in this folder are not installed.
install(FILES ${_synthreg_scene_outputs} DESTINATION ${CMAKE_INSTALL_DATADIR}/synthreg/scenes)
