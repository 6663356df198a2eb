# step(WHAT COMMAND...): runs one stage of an integration check; stops the script with the
# command's output when it fails. STEP_LABEL names the check in the messages.
function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${STEP_LABEL}: ${what} failed (${rc})\n${out}\n${err}")
  endif()
  message(STATUS "${STEP_LABEL}: ${what}: ok")
endfunction()
