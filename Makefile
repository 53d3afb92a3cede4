# tdsim build.
#   make            library build/libtdsim.a and executable build/tdsim
#   make check      build and run every cmocka test (tests/test_*.c)
#   make check SAN=1  the same with AddressSanitizer + UndefinedBehaviorSanitizer (build-san/)
#   make run        the nominal load-step study (cases/load_step_10_75.ini) -> out/load_step_10_75/
#   make bench      the speed targets in one run (scripts/bench.sh): the nominal step against
#                   the former default and a 1/16 deg reference, one cylinder, steady states,
#                   a sweep on 1 and 2 threads, memory
#   make bench-compare  tdsim compare on a trace of 60 cycles x 3600 samples: the time to read,
#                   process and write the report beyond the model runs (target < 1 s)
#   make bench-calibrate  the three calibrations of the shipped test-bed data (friction,
#                   governor, combustion): times and evaluations (scripts/bench_calibrate.sh)
#   make bench-diagnose  tdsim diagnose on the hidden-effect sets (data/testbed/hidden/: the
#                   confusion table, chi^2/dof before and after, the times) and all candidates
#                   of the shipped three-trace and points sets (scripts/bench_diagnose.py)
#   make deps       install the Debian packages tdsim needs (when missing)
#   make fuzz       build the AFL++ harness of the input readers (build/fuzz/tdfuzz-afl); runs nothing
#   make fuzz-run   a time-limited afl-fuzz campaign: FUZZ_READER=cfg|csv|compressor|turbine|nasa7
#                   |table|trace|points|lift|injtable|fuels (default cfg), FUZZ_SECONDS=60; findings in
#                   build/fuzz/out-READER/
#   make readme-figures  rerun the commands README.md quotes and rewrite its figures
#                   (scripts/readme_figures.py; a few minutes; not part of make check)
#   make clean
#   ARCH=           (with any of them) a build for any processor of the architecture, not only
#                   this one (the default, ARCH=-march=native)
#   LTO=            the executable without link-time optimisation (from libtdsim.a)

CC      ?= gcc
.DEFAULT_GOAL := all
# tdsim is built on the machine that runs it: the compiler may use all of that processor's
# instructions and tune for it.  The results are the same: every operation is rounded as written
# (-ffp-contract=off: no contraction into fused multiply-adds, whatever the instructions).
# ARCH= builds for any processor of the architecture.
ARCH    ?= -march=native
# The executable is optimised as one program (link-time optimisation: the small functions of
# one submodel inlined into another's), from its own objects (build/lto/); libtdsim.a and the
# tests are built as usual.  LTO= turns it off.
LTO     ?= -flto=auto
SAN     ?= 0
WERROR  ?= 1
V       ?= 0
ifeq ($(V),1)
  Q :=
else
  Q := @
endif

ifeq ($(SAN),1)
  BUILD   := build-san
  OPT     := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined
  LDSAN   := -fsanitize=address,undefined
else
  BUILD   := build
  OPT     := -O2 -g $(ARCH) -ffp-contract=off -fvect-cost-model=dynamic
  LDSAN   :=
  EXE_LTO := $(LTO)
endif

WARN := -Wall -Wextra -Wshadow -Wpedantic -Wstrict-prototypes -Wmissing-prototypes \
        -Wformat=2 -Wundef -Wcast-qual -Wwrite-strings -Wvla -Wpointer-arith \
        -Wold-style-definition -Wnull-dereference
ifeq ($(WERROR),1)
  WARN += -Werror
endif

CPPFLAGS := -Iinclude -D_POSIX_C_SOURCE=200809L
CFLAGS   := -std=c11 $(OPT) $(WARN) -MMD -MP
LDLIBS   := -lsundials_arkode -lsundials_kinsol -lsundials_nvecserial -lnlopt -linih -lpthread -lm

LIB_SRC  := $(filter-out src/app/main.c,$(wildcard src/*/*.c))
LIB_OBJ  := $(patsubst src/%.c,$(BUILD)/obj/%.o,$(LIB_SRC))
LTO_OBJ  := $(patsubst src/%.c,$(BUILD)/lto/%.o,$(LIB_SRC) src/app/main.c)
TEST_SRC := $(wildcard tests/test_*.c)
TEST_BIN := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRC))
TEST_COMMON_SRC := $(wildcard tests/support/*.c)
TEST_COMMON_OBJ := $(patsubst tests/%.c,$(BUILD)/tobj/%.o,$(TEST_COMMON_SRC))

# The compiler (its version), its flags and the processor ARCH resolves to, recorded: an object
# built with other ones (make ARCH=, WERROR=0, another CC, an upgraded compiler, a build/
# moved to another processor) is rebuilt instead of being linked with the new ones.
BUILD_FLAGS := $(BUILD)/flags
BUILD_FLAGS_NOW := $(CC) $(shell $(CC) -dumpfullversion 2>/dev/null) \
  $(shell $(CC) $(ARCH) -Q --help=target 2>/dev/null | grep -E '^ +-m(arch|tune)=' | tr -s ' \t' ' ') \
  $(CPPFLAGS) $(CFLAGS) $(EXE_LTO)
ifneq ($(BUILD_FLAGS_NOW),$(shell cat $(BUILD_FLAGS) 2>/dev/null))
  $(shell mkdir -p $(BUILD) && printf '%s\n' '$(BUILD_FLAGS_NOW)' > $(BUILD_FLAGS))
endif
# (make clean removes it between the parse and the build)
$(BUILD_FLAGS):
	@mkdir -p $(dir $@)
	@printf '%s\n' '$(BUILD_FLAGS_NOW)' > $@

.PHONY: all check run bench bench-compare bench-calibrate bench-diagnose deps clean fuzz fuzz-run readme-figures
.SECONDARY:
all: $(BUILD)/tdsim $(BUILD)/libtdsim.a

$(BUILD)/obj/%.o: src/%.c $(BUILD_FLAGS)
	@mkdir -p $(dir $@)
	@echo "CC $<"
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/libtdsim.a: $(LIB_OBJ)
	@mkdir -p $(dir $@)
	@echo "AR $@"
	$(Q)rm -f $@ && ar rcs $@ $^

$(BUILD)/lto/%.o: src/%.c $(BUILD_FLAGS)
	@mkdir -p $(dir $@)
	@echo "CC $< (LTO)"
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) $(EXE_LTO) -c $< -o $@

ifneq ($(EXE_LTO),)
$(BUILD)/tdsim: $(LTO_OBJ) $(BUILD_FLAGS)
	@echo "LD $@ (LTO)"
	$(Q)$(CC) $(OPT) $(EXE_LTO) -o $@ $(LTO_OBJ) $(LDLIBS)
else
$(BUILD)/tdsim: $(BUILD)/obj/app/main.o $(BUILD)/libtdsim.a $(BUILD_FLAGS)
	@echo "LD $@"
	$(Q)$(CC) $(LDSAN) -o $@ $(BUILD)/obj/app/main.o $(BUILD)/libtdsim.a $(LDLIBS)
endif

$(BUILD)/tobj/%.o: tests/%.c $(BUILD_FLAGS)
	@mkdir -p $(dir $@)
	@echo "CC $<"
	$(Q)$(CC) $(CPPFLAGS) -Itests/support $(CFLAGS) -c $< -o $@

$(BUILD)/tests/%: $(BUILD)/tobj/%.o $(TEST_COMMON_OBJ) $(BUILD)/libtdsim.a
	@mkdir -p $(dir $@)
	@echo "LD $@"
	$(Q)$(CC) $(LDSAN) $(TEST_LDFLAGS) -o $@ $^ -lcmocka $(LDLIBS) $(TEST_LIBS)

# test_cfg fails allocations on purpose (its out-of-memory test wraps the allocator)
$(BUILD)/tests/test_cfg: TEST_LDFLAGS = -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc
# test_html decodes the browser's screenshot of report.html
$(BUILD)/tests/test_html: TEST_LIBS = -lpng

# Tests run from the project root so that data/, cases/ and tests/data/ resolve.
# The CLI tests use the executable, so it is a prerequisite.  Then the fuzz smoke pass: the
# harness built with the normal compiler (and the sanitizers under SAN=1) reads every file of
# tests/fuzz/corpus/ and fixed mutations of each, each in a child under a time limit.  Last,
# the executable against a portable build without link-time optimisation: the same results to
# the bit (scripts/same_results.sh; not under SAN=1, whose build is another).
check: $(BUILD)/tdsim $(TEST_BIN) $(BUILD)/tdfuzz
	@TDSIM_BIN=$(BUILD)/tdsim sh scripts/run_tests.sh $(TEST_BIN)
	@$(BUILD)/tdfuzz --smoke tests/fuzz/corpus $(BUILD)/fuzz/smoke
ifneq ($(SAN),1)
	+@MAKE='$(MAKE)' sh scripts/same_results.sh $(BUILD)/tdsim
endif

# (mutations are written 4 directories below the root, like the corpus, so includes resolve)
$(BUILD)/tdfuzz: $(BUILD)/tobj/fuzz/tdfuzz.o $(BUILD)/libtdsim.a
	@echo "LD $@"
	$(Q)mkdir -p $(BUILD)/fuzz/smoke
	$(Q)$(CC) $(LDSAN) -o $@ $^ $(LDLIBS)

# AFL++: whichever compiler wrapper the Debian package provides; -Werror is left out (the
# wrapper's clang warns about other things than gcc does).
FUZZ_CC ?= $(firstword $(shell command -v afl-clang-fast afl-gcc-fast 2>/dev/null))
FUZZ_READER ?= cfg
FUZZ_SECONDS ?= 60
fuzz: build/fuzz/tdfuzz-afl

build/fuzz/tdfuzz-afl: $(LIB_SRC) tests/fuzz/tdfuzz.c $(wildcard include/tdsim/*.h)
	@test -n "$(FUZZ_CC)" || { echo "make fuzz: no afl-clang-fast or afl-gcc-fast (apt-get install afl++)"; exit 1; }
	@mkdir -p $(dir $@)
	@echo "AFL $@ ($(FUZZ_CC))"
	$(Q)$(FUZZ_CC) $(CPPFLAGS) -std=c11 -O2 -g $(filter-out -Werror,$(WARN)) -o $@ \
	    $(LIB_SRC) tests/fuzz/tdfuzz.c $(LDLIBS)

# (AFL_NO_AFFINITY: several campaigns may run at once.)
# afl-fuzz writes each input to build/fuzz/out-READER/default/.cur_input: 4 directories below
# the root, like the corpus, so that the corpus's relative includes resolve.
fuzz-run: build/fuzz/tdfuzz-afl
	AFL_SKIP_CPUFREQ=1 AFL_NO_UI=1 AFL_NO_AFFINITY=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 \
	    afl-fuzz -V $(FUZZ_SECONDS) -t 2000 -i tests/fuzz/corpus/$(FUZZ_READER) \
	    -o build/fuzz/out-$(FUZZ_READER) -- build/fuzz/tdfuzz-afl $(FUZZ_READER) @@

run: $(BUILD)/tdsim
	$(BUILD)/tdsim run cases/load_step_10_75.ini

# the speed targets (scripts/bench.sh says which)
bench: $(BUILD)/tdsim
	sh scripts/bench.sh

# The figures of README.md (and data/maps/README.md) from the commands that compute them; the
# library example is compiled with the project's own flags.  Timings need the optimised build.
readme-figures: build/tdsim build/libtdsim.a
	@test "$(SAN)" = 0 || { echo "make readme-figures: not with SAN=1 (it measures timings)"; exit 1; }
	TDSIM_CC='$(CC)' TDSIM_CFLAGS='$(CPPFLAGS) -std=c11 $(OPT) $(WARN)' TDSIM_LDLIBS='$(LDLIBS)' \
	    python3 scripts/readme_figures.py

bench-compare: $(BUILD)/tdsim
	TDSIM_BIN=$(BUILD)/tdsim sh scripts/bench_compare.sh

bench-calibrate: $(BUILD)/tdsim
	TDSIM_BIN=$(BUILD)/tdsim sh scripts/bench_calibrate.sh

bench-diagnose: $(BUILD)/tdsim
	@python3 scripts/bench_diagnose.py --tdsim $(BUILD)/tdsim

deps:
	sh scripts/install_deps.sh

clean:
	rm -rf build build-san

-include $(LIB_OBJ:.o=.d) $(LTO_OBJ:.o=.d) $(BUILD)/obj/app/main.d $(TEST_COMMON_OBJ:.o=.d) $(patsubst $(BUILD)/tests/%,$(BUILD)/tobj/%.d,$(TEST_BIN)) $(BUILD)/tobj/fuzz/tdfuzz.d
