# hil exit status per outcome (sim/exit_codes.h; host_sim/README.md, "Exit status"), with the real
# firmware application: a fault the scenario expects -> 0; the same fault undeclared -> 4; an
# expected fault that does not happen -> 4; a refused command -> 3; an unknown fault name in
# [expect] -> 2; a plot that was not written is not announced; hil_bench --help and a bad
# hil_bench option. Each run is under 1 s of emulated time.
file(MAKE_DIRECTORY ${OUT})
set(common "motor = \"${SRC}/config/motors/table1_L3m59.toml\"\nboard = \"${SRC}/config/boards/nucleo_g431rb_ihm07m1.toml\"\ndesign = \"pi\"\nangle_source = \"true\"\n[reference]\nprofile = \"constant\"\nunit = \"rpm\"\nvalue = 1000.0\n[output]\nsettle_time_s = 0.4\n")
set(short "[[fault]]\nkind = \"phase_short_to_bus\"\nt_s = 0.6\nphase = \"a\"\nrail = \"plus\"\nr_short_ohm = 0.5\n")
file(WRITE ${OUT}/short_undeclared.toml "[scenario]\nname = \"short_undeclared\"\nduration_s = 0.7\n${common}${short}")
file(WRITE ${OUT}/short_expected.toml "[scenario]\nname = \"short_expected\"\nduration_s = 0.7\n${common}[expect]\nfault = \"break_input\"\n${short}")
file(WRITE ${OUT}/no_fault_but_expected.toml "[scenario]\nname = \"no_fault\"\nduration_s = 0.5\n${common}[expect]\nfault = [\"overcurrent\", \"stall\"]\n")
file(WRITE ${OUT}/bad_expect.toml "[scenario]\nname = \"bad_expect\"\nduration_s = 0.5\n${common}[expect]\nfault = \"overcurent\"\n")

function(expect_run rc_want pattern)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
  if(NOT rc EQUAL rc_want)
    message(FATAL_ERROR "${ARGN}: expected exit status ${rc_want}, got ${rc}: ${err}")
  endif()
  if(NOT err MATCHES "${pattern}")
    message(FATAL_ERROR "${ARGN}: stderr does not match '${pattern}': ${err}")
  endif()
endfunction()

expect_run(0 "outcome: fault break_input at t = 0.6[0-9]* s, as the scenario expects"
           ${HIL} run ${OUT}/short_expected.toml --out ${OUT}/r1 --no-plot)
expect_run(4 "outcome: expected no fault, got fault break_input at t = 0.6"
           ${HIL} run ${OUT}/short_undeclared.toml --out ${OUT}/r2 --no-plot)
expect_run(4 "outcome: expected fault overcurrent or fault stall, got no fault"
           ${HIL} run ${OUT}/no_fault_but_expected.toml --out ${OUT}/r3 --no-plot)
expect_run(3 "run stopped: the firmware application refused a command: err angle true"
           ${HIL} run ${OUT}/no_fault_but_expected.toml --out ${OUT}/r4 --no-plot --design robust)
expect_run(2 "bad_expect.toml:[0-9]+: key 'expect.fault': unknown fault 'overcurent'"
           ${HIL} run ${OUT}/bad_expect.toml --out ${OUT}/r5 --no-plot)
# a plot script that fails: the run's files are announced without plot.png
file(WRITE ${OUT}/r6/plot.png "stale")
expect_run(0 "the plot script failed.*wrote ${OUT}/r6/{trace.csv,metrics.json}\n"
           ${CMAKE_COMMAND} -E env HINF_PYTHON=/bin/false ${HIL} run ${OUT}/short_expected.toml --out ${OUT}/r6)
if(EXISTS ${OUT}/r6/plot.png)
  message(FATAL_ERROR "a stale plot.png was left in ${OUT}/r6 after a failed plot")
endif()

execute_process(COMMAND ${HIL_BENCH} --help RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_QUIET)
if(NOT rc EQUAL 0 OR NOT out MATCHES "hil_bench --emulator-only")
  message(FATAL_ERROR "hil_bench --help: exit ${rc}: ${out}")
endif()
expect_run(2 "hil_bench: unknown option '--frobnicate'" ${HIL_BENCH} --frobnicate)
expect_run(2 "repetitions: expected an integer 1..1000, got 'x'" ${HIL_BENCH} ${OUT}/short_expected.toml x)
