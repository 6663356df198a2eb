# Configures, builds and runs tests/runtime/consumer as an integrator would, in a fresh
# folder. -DMODE=subdirectory|package -DSRC=<carm source> -DBUILD=<carm build> -DWORK=<dir>
# package: carm's build is installed to WORK/prefix first, then found with find_package.
file(REMOVE_RECURSE ${WORK})
set(STEP_LABEL "consumer (${MODE})")
include(${CMAKE_CURRENT_LIST_DIR}/step.cmake)
set(extra "")
if(MODE STREQUAL "package")
  step("install carm" ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
  set(extra -DCMAKE_PREFIX_PATH=${WORK}/prefix)
endif()
step("configure" ${CMAKE_COMMAND} -S ${SRC}/tests/runtime/consumer -B ${WORK}/build
     -DCARM_SOURCE_DIR=${SRC} -DCARM_CONSUMER_MODE=${MODE} ${extra})
step("build" ${CMAKE_COMMAND} --build ${WORK}/build)
step("run, double" ${WORK}/build/consumer)
step("run, float" ${WORK}/build/consumer_f32)
