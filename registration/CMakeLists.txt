# synthreg_registration: the ICP family, GICP, colored ICP, IKCP and regrun. Not built yet:
# issue 5 fills this folder. The target exists so that the layout and the install export are
# fixed now and later modules only add sources.
add_library(synthreg_registration INTERFACE)
add_library(synthreg::registration ALIAS synthreg_registration)
target_link_libraries(synthreg_registration INTERFACE synthreg_core)
install(TARGETS synthreg_registration EXPORT synthregTargets)
