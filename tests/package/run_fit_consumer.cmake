# Installs carm's build to WORK/prefix, checks the installed fitter headers, simulates a
# dataset with the build's carm-sim (the consumer itself simulates nothing), then configures,
# builds and runs tests/package/consumer against the prefix.
# -DSRC=<carm source> -DBUILD=<carm build> -DWORK=<dir> -DCARM_SIM=<carm-sim>
# -DPYTHON=<python3> -DGENERATOR=<cmake generator> -DCXX=<c++> -DC=<cc>
file(REMOVE_RECURSE ${WORK})
set(STEP_LABEL "carm::fit consumer")
include(${SRC}/tests/runtime/consumer/step.cmake)
step("install carm" ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
step("installed headers include only the installed tree, Eigen, OpenCV, cJSON and the system"
     ${PYTHON} ${SRC}/tests/package/check_installed_headers.py ${WORK}/prefix/include)
step("simulate the dataset (carm-sim)" ${CARM_SIM} -o ${WORK}/data --sid 1000 --holdout --seed 7)
step("configure" ${CMAKE_COMMAND} -S ${SRC}/tests/package/consumer -B ${WORK}/build
     -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX}
     -DCMAKE_C_COMPILER=${C} -DCMAKE_PREFIX_PATH=${WORK}/prefix)
step("build" ${CMAKE_COMMAND} --build ${WORK}/build)
# Its one line of figures is the test's result: shown whether it passes or not.
execute_process(COMMAND ${WORK}/build/fit_consumer ${WORK}/data/dataset.json
                        ${WORK}/data/holdout.json ${WORK}/model.carm
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${STEP_LABEL}: calibrate, write and load the blob failed (${rc})")
endif()
step("the independent decoder accepts the blob"
     ${PYTHON} ${SRC}/tools/carm_blob_dump.py ${WORK}/model.carm)
