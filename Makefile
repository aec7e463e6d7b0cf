# lumisurvey: `make run` opens the app, `make test` runs every check. Each installs what it needs first.

CARGO ?= cargo
# Debian packages the build and the tests need: ALSA headers for the capture, fonts for plots, a sound
# server with ALSA's pulse plugin for the end-to-end capture test, the libraries the window opens at run
# time (OpenGL by Mesa, X11 and Wayland input), and a virtual display with screenshot tools for its test.
DEB_PACKAGES := pkg-config libasound2-dev fonts-dejavu-core pulseaudio pulseaudio-utils libasound2-plugins \
	libgl1-mesa-dri libegl1 libxkbcommon-x11-0 libxcursor1 libxrandr2 libxi6 libwayland-client0 \
	xvfb x11-apps imagemagick xdotool

.PHONY: run test deps lint fmt sweep bench screenshots demo figures fuzz install uninstall

deps:
	@missing=""; for p in $(DEB_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
		echo "installing:$$missing"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi
	@command -v $(CARGO) >/dev/null || { echo "cargo is missing: install Rust from https://rustup.rs"; exit 1; }

run: deps
	$(CARGO) run --release -p lumisurvey

# A desktop install for this user: the release binary in ~/.local/bin, a menu entry and its icon where the
# desktop looks (XDG). `make uninstall` removes just those three files.
PREFIX ?= $(HOME)/.local
BIN_DIR := $(PREFIX)/bin
APPS_DIR := $(PREFIX)/share/applications
ICON_DIR := $(PREFIX)/share/icons/hicolor/256x256/apps
# Tells the desktop of the new entry and icon, where its tools are installed.
REFRESH_DESKTOP := (command -v update-desktop-database >/dev/null && update-desktop-database "$(APPS_DIR)"; \
	command -v gtk-update-icon-cache >/dev/null && gtk-update-icon-cache -q -t "$(PREFIX)/share/icons/hicolor"; true)
# Where cargo builds (a CARGO_TARGET_DIR in the environment is honoured).
TARGET_DIR ?= $(or $(CARGO_TARGET_DIR),target)

install: deps
	$(CARGO) build --release -p lumisurvey
	install -D -m 755 "$(TARGET_DIR)/release/lumisurvey" "$(BIN_DIR)/lumisurvey"
	install -D -m 644 assets/icon/lumisurvey.png "$(ICON_DIR)/lumisurvey.png"
	mkdir -p "$(APPS_DIR)"
	sed 's|^Exec=lumisurvey|Exec=$(BIN_DIR)/lumisurvey|' assets/icon/lumisurvey.desktop > "$(APPS_DIR)/lumisurvey.desktop"
	@$(REFRESH_DESKTOP)
	@echo "installed $(BIN_DIR)/lumisurvey, its menu entry and its icon"

uninstall:
	rm -f "$(BIN_DIR)/lumisurvey" "$(APPS_DIR)/lumisurvey.desktop" "$(ICON_DIR)/lumisurvey.png"
	@$(REFRESH_DESKTOP)

lint: deps
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

test: lint
	$(CARGO) build --workspace --all-targets
	$(CARGO) test --workspace

# The frame error rate sweeps: docs/fer_sweep.{csv,png,txt}, docs/fer_at_20db.csv and, for a weaker beacon
# under a stronger one, docs/sic_sweep.{csv,png,txt}; and the share of simulated photos decoded, docs/photo_grid.{csv,txt}.
sweep: deps
	$(CARGO) test --release -p lumisurvey-tests --test sweep --test photo_grid -- --ignored --nocapture --test-threads 1

# The demo survey the app opens first and its floor plan: surveys/demo.ron, assets/demo_floor.png.
demo: deps
	$(CARGO) test -p lumisurvey-tests --test demo -- --ignored write_the_demo

# The README's screenshots: the window under Xvfb (live, frozen, surveying, localizing, the light field,
# a photo decoded), into docs/.
screenshots: deps
	$(CARGO) build -p lumisurvey
	LUMISURVEY_UPDATE_DOCS=1 $(CARGO) test -p lumisurvey-tests --test window

# The paper's Figures 7, 8 and 9 made by `lumisurvey plot` into docs/: the demo survey's light field and
# strength against distance (its models fit in a scratch folder), and the bit error rate of a beacon fading by
# 30 dB over 20 s.
figures: deps
	$(CARGO) build --release -p lumisurvey
	@set -e; d=$$(mktemp -d); bin="$(TARGET_DIR)/release/lumisurvey"; \
	cp surveys/demo.ron $$d/demo.ron; \
	$$bin gp fit --survey $$d/demo.ron --ard; \
	$$bin plot gp --models $$d/demo.models.ron --beacon 0x0101 -o docs/fig7_light_field.png; \
	$$bin plot strength --survey $$d/demo.ron --beacon 0x0101 -o docs/fig8_strength.png; \
	$$bin simulate audio -o $$d/fade.wav --seconds 20 --snr-db 16 --fade-db 30; \
	$$bin plot ber $$d/fade.wav --id 0x1234 -o docs/fig9_ber.png; \
	rm -rf $$d

bench: deps
	$(CARGO) bench --workspace

# Fuzzing (nightly and cargo-fuzz, never needed by `make test`): seeds fuzz/corpus/ from the simulator, then
# runs every target of fuzz/ for FUZZ_SECONDS each. A crash stops it, naming its reproducer; copy that into
# fuzz/regressions/NAME/, which the fuzz_regressions test replays on stable.
FUZZ_SECONDS ?= 600
FUZZ_CARGO ?= cargo +nightly
fuzz: deps
	@$(FUZZ_CARGO) fuzz --version >/dev/null 2>&1 || $(FUZZ_CARGO) install cargo-fuzz
	CARGO="$(CARGO)" fuzz/seed.sh
	FUZZ_CARGO="$(FUZZ_CARGO)" FUZZ_SECONDS=$(FUZZ_SECONDS) fuzz/run.sh
