# The SDK part of the ABI tag (docs/design.md, "Plugin ABI"): a hash of the SDK headers' content.
# Used by the main build (framework/CMakeLists.txt) and by the test fixture that stands for a
# plugin built against a changed SDK (framework/tests/fixtures).

# flexloc_sdk_headers_hash(<include dir holding flexloc/> <out var>)
# SHA-256 over the name and content of every header directly in <dir>/flexloc/ (the types that
# cross the plugin boundary; subfolders such as testing/ and the generated sdk_abi.hpp are not
# part of it), first 16 hex digits.
function(flexloc_sdk_headers_hash include_dir out_var)
  file(GLOB headers LIST_DIRECTORIES false "${include_dir}/flexloc/*.hpp")
  list(FILTER headers EXCLUDE REGEX "/sdk_abi\\.hpp$")
  list(SORT headers)
  set(digest_input "")
  foreach(header ${headers})
    get_filename_component(header_name ${header} NAME)
    file(SHA256 ${header} header_hash)
    string(APPEND digest_input "${header_name} ${header_hash}\n")
  endforeach()
  string(SHA256 digest "${digest_input}")
  string(SUBSTRING ${digest} 0 16 digest)
  set(${out_var} ${digest} PARENT_SCOPE)
endfunction()

# flexloc_write_sdk_abi_header(<include dir holding flexloc/> <output dir>)
# Writes <output dir>/flexloc/sdk_abi.hpp with the SDK version and the headers' hash, and makes
# CMake re-run when one of the headers changes (so the hash always matches them). Sets
# FLEXLOC_SDK_HEADERS_HASH in the caller's scope.
function(flexloc_write_sdk_abi_header include_dir output_dir)
  flexloc_sdk_headers_hash(${include_dir} FLEXLOC_SDK_HEADERS_HASH)
  file(GLOB headers LIST_DIRECTORIES false "${include_dir}/flexloc/*.hpp")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${headers})
  configure_file(${FLEXLOC_CMAKE_DIR}/sdk_abi.hpp.in ${output_dir}/flexloc/sdk_abi.hpp @ONLY)
  set(FLEXLOC_SDK_HEADERS_HASH ${FLEXLOC_SDK_HEADERS_HASH} PARENT_SCOPE)
endfunction()

set(FLEXLOC_CMAKE_DIR ${CMAKE_CURRENT_LIST_DIR})
