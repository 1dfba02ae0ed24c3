# cmake -DDIR=<path> -P fresh_dir.cmake: remove DIR and create it empty.
# The test run's scratch folder (TMPDIR of every test): emptied at the start
# of each ctest run, so a run keeps the previous run's files only until the
# next one starts (for looking at a failure) and never accumulates.
if(NOT DIR)
  message(FATAL_ERROR "fresh_dir.cmake: DIR is not set")
endif()
file(REMOVE_RECURSE "${DIR}")
file(MAKE_DIRECTORY "${DIR}")
