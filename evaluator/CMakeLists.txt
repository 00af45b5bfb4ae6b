# synthreg_evaluator: regeval's metrics, statistics and reports. Not built yet: issue 4 fills
# this folder. The target exists so that the layout and the install export are fixed now.
add_library(synthreg_evaluator INTERFACE)
add_library(synthreg::evaluator ALIAS synthreg_evaluator)
target_link_libraries(synthreg_evaluator INTERFACE synthreg_core)
install(TARGETS synthreg_evaluator EXPORT synthregTargets)
