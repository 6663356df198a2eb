# The runtime-only build of carm itself with a C compiler alone: -DCARM_RUNTIME_ONLY=ON and
# a C++ compiler that does not exist. Configures, builds and runs its tests in WORK.
# -DSRC=<carm source> -DWORK=<dir> -DGENERATOR=<cmake generator>
file(REMOVE_RECURSE ${WORK})
set(STEP_LABEL "runtime-only build")
include(${CMAKE_CURRENT_LIST_DIR}/step.cmake)
step("configure" ${CMAKE_COMMAND} -S ${SRC} -B ${WORK} -G ${GENERATOR} -DCARM_RUNTIME_ONLY=ON
     -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=/nonexistent/c++)
step("build" ${CMAKE_COMMAND} --build ${WORK})
step("its tests" ${CMAKE_CTEST_COMMAND} --test-dir ${WORK} --output-on-failure)
