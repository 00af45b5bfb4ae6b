# Bundled scenes are authored by a program at build time (reproducible, nothing binary committed).
# Placeholder until scenes/author_scenes.cpp lands.
add_custom_target(synthreg_scenes)
