# dsond build. `make` builds build/dsond; `make run` and `make test` first
# install what is missing (`make deps`), then build, then serve or test.
# SANITIZE=address,undefined builds everything with those sanitizers.

CC        ?= cc
PREFIX    ?= /usr/local
DESTDIR   ?=
SANITIZE  ?=
BUILD     := build
VERSION   := 0.1.0
COMMIT    := $(shell git rev-parse --short HEAD 2>/dev/null || echo unknown)

# Debian 12 packages the build and the tests need (curl only for tests;
# nodejs runs the JavaScript example, chromium-headless-shell the page's
# browser test).
DEB_PACKAGES := build-essential pkg-config libmicrohttpd-dev libjansson-dev \
                libsqlite3-dev zlib1g-dev libcurl4-openssl-dev curl procps python3-yaml systemd \
                nodejs chromium-headless-shell
# clang-format and clang-tidy keep the house style and find bugs
# (`make format-check`, `make lint`; README "Development"); CI runs both.
DEB_PACKAGES += clang-format clang-tidy
PKGS_CORE    := jansson sqlite3 zlib
PKGS_SERVER  := libmicrohttpd

PKG_CFLAGS  = $(shell pkg-config --cflags $(PKGS_CORE) $(PKGS_SERVER) 2>/dev/null)
PKG_LIBS    = $(shell pkg-config --libs $(PKGS_CORE) 2>/dev/null) -lm -lpthread
SERVER_LIBS = $(shell pkg-config --libs $(PKGS_SERVER) 2>/dev/null) -lpthread
CURL_LIBS   = $(shell pkg-config --libs libcurl 2>/dev/null)

# -iquote core: core/limits.h must not shadow the system <limits.h>.
# -Wno-format-truncation: error details and JSON pointers are cut to fixed
# buffers on purpose (snprintf), which that warning reports as a fault.
WARNINGS := -Wall -Wextra -Werror -Wformat=2 -Wshadow -Wstrict-prototypes \
            -Wmissing-prototypes -Wpointer-arith -Wvla -Wno-missing-field-initializers \
            -Wno-format-truncation -Wno-unknown-warning-option
# No -DNDEBUG in any build: core/'s asserts state invariants and stay on.
OPT      := -O2
ifneq ($(SANITIZE),)
OPT      := -O1 -fsanitize=$(SANITIZE) -fno-sanitize-recover=all -fno-omit-frame-pointer
endif
CFLAGS_ALL  = -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -g $(OPT) $(WARNINGS) \
              -MMD -MP -iquote core -iquote $(BUILD)/gen $(PKG_CFLAGS) $(CFLAGS) \
              -DDSOND_VERSION='"$(VERSION)"' -DDSOND_COMMIT='"$(COMMIT)"'
LDFLAGS_ALL = $(if $(SANITIZE),-fsanitize=$(SANITIZE)) $(LDFLAGS)

CORE_SRC   := $(wildcard core/*.c)
SERVER_SRC := $(wildcard server/*.c)
UNIT_SRC   := $(wildcard tests/unit/test_*.c)
FUZZ_SRC   := $(wildcard tests/fuzz/fuzz_*.c)
BENCH_SRC  := $(wildcard tests/bench/bench_*.c)
SCHEMA_SQL := $(sort $(wildcard schema/*.sql))

CORE_OBJ   := $(CORE_SRC:%.c=$(BUILD)/obj/%.o) $(BUILD)/obj/gen/schema_sql.o
SERVER_OBJ := $(SERVER_SRC:%.c=$(BUILD)/obj/%.o) $(BUILD)/obj/gen/ui_page.o
HARNESS_OBJ:= $(BUILD)/obj/tests/unit/harness.o
FIXTURE_OBJ:= $(BUILD)/obj/tests/unit/fixture.o
# Raw HTTP over a socket (tests/api/raw_http.c): the API tests' and fuzz_http's.
RAW_HTTP_OBJ:= $(BUILD)/obj/tests/api/raw_http.o
UNIT_BIN   := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)
FUZZ_BIN   := $(FUZZ_SRC:tests/fuzz/%.c=$(BUILD)/tests/%)
BENCH_BIN  := $(BENCH_SRC:tests/bench/%.c=$(BUILD)/bench/%)
API_SRC    := $(wildcard tests/api/*_test.c)
API_BIN    := $(API_SRC:tests/api/%.c=$(BUILD)/tests/%)

.PHONY: all deps run test test-build fuzz fuzz-run bench install clean format
.PHONY: format-check compdb lint
# Keep object files that pattern chains would delete as intermediates.
.SECONDARY:

all: $(BUILD)/dsond

deps:
	@missing=""; \
	for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'ok installed' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "make deps: installing$$missing"; \
	  sudo=""; [ "$$(id -u)" -eq 0 ] || sudo=sudo; \
	  $$sudo apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -qq --no-install-recommends $$missing; \
	fi

# Serves on the embedded defaults with the demo figure, its morphs, scene
# and pose ingested (a no-op when they are already in the cache).
run: deps
	@$(MAKE) --no-print-directory all
	$(BUILD)/dsond ingest --as /data/dsond/Demo/DemoFigure.dsf deploy/demo/DemoFigure.dsf
	$(BUILD)/dsond ingest --as /data/dsond/Demo/Morphs/DemoMorphs.dsf deploy/demo/DemoMorphs.dsf
	$(BUILD)/dsond ingest --as /Scenes/dsond/DemoScene.duf deploy/demo/DemoScene.duf
	$(BUILD)/dsond ingest --as /Presets/dsond/DemoWave.duf deploy/demo/DemoWave.duf
	exec $(BUILD)/dsond serve

test: deps
	@$(MAKE) --no-print-directory test-build
	@DSOND_BIN=$(BUILD)/dsond tests/run.sh $(UNIT_BIN) $(FUZZ_BIN) $(API_BIN) tests/readme_examples.sh tests/deploy_check.sh \
	  tests/examples_check.sh tests/browser_check.py

test-build: $(BUILD)/dsond $(UNIT_BIN) $(FUZZ_BIN) $(API_BIN)

# What only `make container-test` needs (a container engine without a
# daemon, its runtime, and debootstrap for the Debian base image), installed
# the way `make deps` installs DEB_PACKAGES; tests/container_check.sh runs
# `make container-deps` itself when one is missing.
CONTAINER_PACKAGES := podman runc debootstrap
.PHONY: container-deps container-test

container-deps:
	@$(MAKE) --no-print-directory deps DEB_PACKAGES='$(CONTAINER_PACKAGES)'

# deploy/Dockerfile built from the working tree and run as README "Docker"
# and deploy/compose.yaml say (tests/container_check.sh; a few minutes, the
# Debian base cached in podman's store and build/container/). Skips, never
# passes, where the machine cannot run containers.
container-test: deps
	@tests/run.sh tests/container_check.sh

# What only `make bench` needs (the HTTP load generator), installed the way
# `make deps` installs DEB_PACKAGES; not a build or test dependency.
BENCH_PACKAGES := wrk

# The core benchmarks, then tests/bench/http_bench.sh: a real dsond under
# wrk, each figure as a ratio to /healthz in the same run (about 2 minutes).
bench: deps
	@$(MAKE) --no-print-directory deps DEB_PACKAGES='$(BENCH_PACKAGES)'
	@$(MAKE) --no-print-directory $(BUILD)/dsond $(BENCH_BIN)
	@for b in $(BENCH_BIN); do echo "== $$b"; $$b || exit 1; done
	@echo "== tests/bench/http_bench.sh"; DSOND_BIN=$(BUILD)/dsond tests/bench/http_bench.sh
	@echo "== tests/bench/deep_http_bench.sh"; DSOND_BIN=$(BUILD)/dsond tests/bench/deep_http_bench.sh

# libFuzzer builds (clang) in their own folder, the core instrumented too;
# `make test` replays the same harnesses on their corpora with gcc.
FUZZ_TIME ?= 60
FUZZ_NAMES := $(FUZZ_SRC:tests/fuzz/%.c=%)
fuzz:
	@$(MAKE) --no-print-directory CC=clang SANITIZE=address,undefined \
	  CFLAGS=-fsanitize=fuzzer-no-link BUILD=$(BUILD)/fuzzing fuzz-run

fuzz-run: $(FUZZ_NAMES:%=$(BUILD)/fuzzer/%)
	@for f in $(FUZZ_NAMES); do \
	  mkdir -p $(BUILD)/fuzzer/corpus-$$f; \
	  echo "== $$f for $(FUZZ_TIME) s"; \
	  $(BUILD)/fuzzer/$$f -max_total_time=$(FUZZ_TIME) -max_len=65536 \
	    -artifact_prefix=$(BUILD)/fuzzer/$$f- $(BUILD)/fuzzer/corpus-$$f tests/fuzz/corpus/$$f || exit 1; \
	done

$(BUILD)/fuzzer/fuzz_%: $(BUILD)/obj/tests/fuzz/fuzz_%.o $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -fsanitize=fuzzer -o $@ $^ $(PKG_LIBS)

# The binary, the systemd unit (paths rewritten to PREFIX), the --help text,
# the environment file example, the OpenAPI document and the demo files its
# examples upload (its externalValue paths rewritten to point at them);
# works unprivileged into a DESTDIR. deploy/Dockerfile runs exactly this.
install: $(BUILD)/dsond
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib/systemd/system $(DESTDIR)$(PREFIX)/share/doc/dsond
	install -m 0755 $(BUILD)/dsond $(DESTDIR)$(PREFIX)/bin/dsond
	sed 's|/usr/local/|$(PREFIX)/|g' deploy/systemd/dsond.service > $(DESTDIR)$(PREFIX)/lib/systemd/system/dsond.service
	chmod 0644 $(DESTDIR)$(PREFIX)/lib/systemd/system/dsond.service
	$(BUILD)/dsond --help > $(DESTDIR)$(PREFIX)/share/doc/dsond/dsond.txt
	chmod 0644 $(DESTDIR)$(PREFIX)/share/doc/dsond/dsond.txt
	install -m 0644 deploy/systemd/dsond.env $(DESTDIR)$(PREFIX)/share/doc/dsond/dsond.env.example
	sed 's|"externalValue": "\.\./deploy/demo/|"externalValue": "demo/|' schema/openapi.yaml > $(DESTDIR)$(PREFIX)/share/doc/dsond/openapi.yaml
	chmod 0644 $(DESTDIR)$(PREFIX)/share/doc/dsond/openapi.yaml
	install -d $(DESTDIR)$(PREFIX)/share/doc/dsond/demo
	install -m 0644 deploy/demo/DemoFigure.dsf deploy/demo/DemoMorphs.dsf deploy/demo/DemoScene.duf \
	  deploy/demo/DemoWave.duf deploy/demo/DemoPackage.zip $(DESTDIR)$(PREFIX)/share/doc/dsond/demo/

clean:
	rm -rf $(BUILD)

# The style is .clang-format's; format rewrites the files in place,
# format-check only lists those that differ from it (and then fails).
FORMAT_SRC := $(wildcard core/*.[ch] server/*.[ch] tests/*/*.[ch])
format: deps
	@clang-format -i $(FORMAT_SRC)

format-check: deps
	@status=0; for f in $(FORMAT_SRC); do \
	  clang-format "$$f" | cmp -s - "$$f" || { echo "not formatted: $$f"; status=1; }; \
	done; exit $$status

# build/compile_commands.json for clang-tidy and editors, written from this
# Makefile's own flags (no build wrapper such as bear): one entry per source
# with the command `make` runs for it, less the dependency-file flags.
comma := ,
COMPDB_SRC   := $(CORE_SRC) $(SERVER_SRC) $(wildcard tests/*/*.c)
COMPDB_FLAGS  = $(subst ",\",$(subst \,\\,$(filter-out -MMD -MP,$(CFLAGS_ALL))))
COMPDB_ENTRY  = {"directory": "$(CURDIR)", "file": "$(1)", \
  "command": "$(CC) $(COMPDB_FLAGS) -c -o $(BUILD)/obj/$(1:.c=.o) $(1)"}
define newline


endef
COMPDB_JSON   = [$(foreach f,$(COMPDB_SRC),$(if $(filter-out $(firstword $(COMPDB_SRC)),$(f)),$(comma))$(newline)$(call COMPDB_ENTRY,$(f)))$(newline)]
compdb:
	$(shell mkdir -p $(BUILD))
	$(file >$(BUILD)/compile_commands.json,$(COMPDB_JSON))
	@echo "wrote $(BUILD)/compile_commands.json ($(words $(COMPDB_SRC)) files)"

# clang-tidy over core/ and server/ with .clang-tidy's checks, every finding
# an error; LINT_JOBS files at a time, each file's findings printed together
# (without clang-tidy's count of the warnings it did not show).
LINT_SRC  := $(CORE_SRC) $(SERVER_SRC)
LINT_JOBS ?= 2
lint: deps compdb
	@printf '%s\n' $(LINT_SRC) | xargs -n 1 -P $(LINT_JOBS) sh -c \
	  'out=$$(clang-tidy -p $(BUILD) --quiet "$$0" 2>&1); rc=$$?; \
	   printf "%s\n" "$$out" | grep -v -e "^[0-9]* warnings\{0,1\} generated\.$$" -e "^$$"; exit $$rc' \
	  || { echo "make lint: clang-tidy found problems (above)"; exit 1; }
	@echo "make lint: clean ($(words $(LINT_SRC)) files)"

$(BUILD)/dsond: $(SERVER_OBJ) $(BUILD)/libdsoncore.a
	$(CC) $(LDFLAGS_ALL) -o $@ $(SERVER_OBJ) $(BUILD)/libdsoncore.a $(PKG_LIBS) $(SERVER_LIBS)

$(BUILD)/libdsoncore.a: $(CORE_OBJ)
	rm -f $@ && ar rcs $@ $^

$(BUILD)/tests/test_%: $(BUILD)/obj/tests/unit/test_%.o $(HARNESS_OBJ) $(FIXTURE_OBJ) $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(PKG_LIBS)

# test_alloc fails core/'s allocations one at a time: the link hands its
# calls of these to the test's __wrap_ functions, so core/ needs no hook.
$(BUILD)/tests/test_alloc: LDFLAGS_ALL += -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc \
  -Wl,--wrap=strdup,--wrap=strndup,--wrap=asprintf,--wrap=vasprintf

# fuzz_http runs the server itself in-process: every server/ module but main.
SERVER_LIB_OBJ := $(filter-out $(BUILD)/obj/server/main.o,$(SERVER_OBJ))
$(BUILD)/tests/fuzz_http: $(BUILD)/obj/tests/fuzz/fuzz_http.o $(BUILD)/obj/tests/fuzz/replay.o $(RAW_HTTP_OBJ) $(SERVER_LIB_OBJ) $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(PKG_LIBS) $(SERVER_LIBS)

$(BUILD)/fuzzer/fuzz_http: $(BUILD)/obj/tests/fuzz/fuzz_http.o $(RAW_HTTP_OBJ) $(SERVER_LIB_OBJ) $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -fsanitize=fuzzer -o $@ $^ $(PKG_LIBS) $(SERVER_LIBS)

$(BUILD)/tests/fuzz_%: $(BUILD)/obj/tests/fuzz/fuzz_%.o $(BUILD)/obj/tests/fuzz/replay.o $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(PKG_LIBS)

$(BUILD)/tests/%_test: $(BUILD)/obj/tests/api/%_test.o $(BUILD)/obj/tests/api/api_client.o $(RAW_HTTP_OBJ) $(HARNESS_OBJ) $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(PKG_LIBS) $(CURL_LIBS)

# The api_*_test programs (the API's topics) share tests/api/api_checks.c.
$(filter $(BUILD)/tests/api_%_test,$(API_BIN)): $(BUILD)/obj/tests/api/api_checks.o
# The ops_*_test programs (what operators rely on) read /metrics with tests/api/prom_text.c.
$(filter $(BUILD)/tests/ops_%_test,$(API_BIN)): $(BUILD)/obj/tests/api/prom_text.o

$(BUILD)/bench/bench_%: $(BUILD)/obj/tests/bench/bench_%.o $(BUILD)/libdsoncore.a
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(PKG_LIBS) $(CURL_LIBS)

# bench_ingest runs its dsond serve through tests/api/api_client.c.
$(BUILD)/bench/bench_ingest: $(BUILD)/obj/tests/api/api_client.o $(RAW_HTTP_OBJ) $(HARNESS_OBJ)

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_ALL) -c -o $@ $<

$(BUILD)/obj/gen/schema_sql.o: $(BUILD)/gen/schema_sql.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_ALL) -c -o $@ $<

# The schema files are embedded in the binary so that a deployed dsond can
# never run against migrations other than the ones it was built with.
$(BUILD)/gen/schema_sql.c: $(SCHEMA_SQL) Makefile
	@mkdir -p $(@D)
	@{ echo '/* generated from the schema/ folder by the Makefile; do not edit */'; \
	   echo '#include "schema_sql.h"'; \
	   echo 'const struct schema_migration schema_migrations[] = {'; \
	   for f in $(SCHEMA_SQL); do \
	     printf '    {"%s",\n' "$$(basename $$f)"; \
	     sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/^/        "/' -e 's/$$/\\n"/' $$f; \
	     echo '    },'; \
	   done; \
	   echo '};'; \
	   echo 'const int schema_migration_count = (int)(sizeof schema_migrations / sizeof schema_migrations[0]);'; \
	 } > $@

# The pose page is embedded byte for byte (od, not a C string: its script
# would meet C's trigraphs and escapes), so a deployed dsond needs no files.
$(BUILD)/gen/ui_page.c: server/ui.html Makefile
	@mkdir -p $(@D)
	@{ echo '/* generated from server/ui.html by the Makefile; do not edit */'; \
	   echo '#include "ui_page.h"'; \
	   echo 'const unsigned char ui_page[] = {'; \
	   od -An -v -tx1 server/ui.html | sed -e 's/ *\([0-9a-f][0-9a-f]\)/0x\1,/g'; \
	   echo '};'; \
	   echo 'const size_t ui_page_len = sizeof ui_page;'; \
	 } > $@

$(BUILD)/obj/gen/ui_page.o: $(BUILD)/gen/ui_page.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_ALL) -iquote server -c -o $@ $<

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
