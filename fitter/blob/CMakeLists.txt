# The .carm blob (docs/blob-format.md): writer, validating reader, and the JSON twin.
add_library(carm_blob STATIC blob_common.cpp blob_writer.cpp blob_reader.cpp blob_json.cpp)
add_library(carm::blob ALIAS carm_blob)
target_include_directories(carm_blob PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_blob PUBLIC cxx_std_17)
target_link_libraries(carm_blob PUBLIC carm_model carm_util PRIVATE cjson)
