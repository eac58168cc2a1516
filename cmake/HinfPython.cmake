# Pick a Python 3 that can import matplotlib (for plots) and tomllib (tests/target/icount.py).
# A pyenv Python may come first on PATH without Debian's matplotlib: do not assume `python3`.
set(HINF_PYTHON "" CACHE FILEPATH "Python interpreter with matplotlib and tomllib")
if(NOT HINF_PYTHON)
  foreach(candidate /usr/bin/python3 python3 python)
    find_program(_hinf_py_${candidate} NAMES ${candidate} NO_CACHE)
    set(_py "${_hinf_py_${candidate}}")
    if(_py)
      execute_process(COMMAND ${_py} -c "import matplotlib, tomllib"
                      RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
      if(_rc EQUAL 0)
        set(HINF_PYTHON "${_py}" CACHE FILEPATH "Python interpreter with matplotlib and tomllib" FORCE)
        break()
      endif()
    endif()
  endforeach()
endif()
if(NOT HINF_PYTHON)
  message(WARNING "No Python 3 with matplotlib and tomllib found: plots are disabled "
                  "(tools/bootstrap.sh installs python3-matplotlib)")
else()
  message(STATUS "Python for plots and scripts: ${HINF_PYTHON}")
endif()
