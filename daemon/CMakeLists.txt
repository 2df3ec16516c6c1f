# Libraries of the daemon that the CLI reuses: catalogue, analysis, capture (and later the flarerigd binary).
add_library(flarerig_catalog STATIC
  catalog/database.cpp catalog/sqlite_database.cpp catalog/sqlite_read_only_query.cpp catalog/migrations.cpp catalog/catalog.cpp catalog/progress.cpp catalog/queries.cpp catalog/verify.cpp catalog/dataset_files.cpp catalog/calibration_store.cpp catalog/view_store.cpp catalog/synth_queries.cpp ${FLARERIG_MIGRATIONS_CPP}
  catalog/pg/pg_connection.cpp catalog/pg/pg_dialect.cpp catalog/pg/pg_database.cpp catalog/pg/pg_read_only_query.cpp catalog/pg/pg_native_query.cpp)
# Ghost analyses per capture (the catalogue side of flarerig_analysis's ghost model).
add_library(flarerig_ghost_store STATIC catalog/ghost_store.cpp catalog/fused_ground_truth.cpp catalog/reflective_pair_store.cpp)
target_link_libraries(flarerig_ghost_store PUBLIC flarerig_catalog flarerig_analysis PRIVATE flarerig_warnings)
add_dependencies(flarerig_catalog flarerig_schema)
# libpq: a rig catalogue on a PostgreSQL server behind the same Database API (catalog/pg/pg_database.h).
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET GLOBAL libpq)
target_link_libraries(flarerig_catalog PUBLIC flarerig_core SQLite::SQLite3 nlohmann_json::nlohmann_json PRIVATE PkgConfig::LIBPQ flarerig_warnings)

# The optical model (lens state, pupil PSF, field PSF, night scene, renderer, sensor): what the sim camera
# renders through and what `flarerig synth` and `flarerig psf` draw templates from. Product code: mocks/
# builds on it, never the other way.
add_library(flarerig_optics STATIC optics/lens_state.cpp optics/pupil_psf.cpp optics/field_psf.cpp optics/night_scene.cpp
  optics/renderer.cpp optics/splat_lowrank.cpp optics/slider_scene.cpp optics/sensor.cpp)
target_link_libraries(flarerig_optics PUBLIC flarerig_core PRIVATE flarerig_warnings)

add_library(flarerig_analysis STATIC
  analysis/light_sources.cpp analysis/subpixel_shift.cpp analysis/scene_change.cpp analysis/static_check.cpp analysis/static_verdict.cpp analysis/reduced_level.cpp analysis/static_check_input.cpp analysis/noise_model.cpp analysis/masked_search.cpp analysis/alignment_block.cpp analysis/pooled_alignment.cpp analysis/static_motion.cpp analysis/defocused_blobs.cpp
  analysis/overlay.cpp analysis/psf_similarity.cpp analysis/psf_field.cpp analysis/psf_field_curve.cpp analysis/psf_field_input.cpp analysis/psf_heatmap.cpp
  analysis/ghost_candidates.cpp analysis/ghost_model.cpp analysis/ghost_analysis.cpp analysis/ghost_overlay.cpp analysis/sharpness.cpp
  analysis/view_registration.cpp analysis/layered_registration.cpp analysis/robust_stack.cpp analysis/multiview_fusion.cpp)
target_link_libraries(flarerig_analysis PUBLIC flarerig_core nlohmann_json::nlohmann_json PRIVATE flarerig_warnings)

add_library(flarerig_capture STATIC capture/shot_recorder.cpp)
target_link_libraries(flarerig_capture PUBLIC flarerig_catalog flarerig_analysis flarerig_drivers nlohmann_json::nlohmann_json
  spdlog::spdlog PRIVATE flarerig_warnings)

# The capture protocol engine (flarerigd runs it; unit tests drive it directly).
# The engine core, its session kinds (capture, calibration) and the worker that runs it (flarerigd, the
# standalone calibrate and the demo use it; unit tests drive the core directly).
add_library(flarerig_engine STATIC engine/camera_lock.cpp engine/engine_core.cpp engine/kind_registry.cpp
  engine/session_start.cpp engine/engine_host.cpp engine/scripted_session.cpp engine/reconcile.cpp engine/kinds/kind_list.cpp
  engine/kinds/capture/plan.cpp engine/kinds/capture/capture_protocol.cpp engine/kinds/capture/capture_kind.cpp
  engine/kinds/capture/capture_shoot.cpp engine/kinds/capture/capture_status.cpp engine/kinds/capture/capture_registration.cpp
  engine/kinds/calibration/calibration_plan.cpp engine/kinds/calibration/calibration_kind.cpp
  engine/kinds/calibration/calibration_analysis.cpp engine/kinds/calibration/calibration_registration.cpp
  engine/kinds/multiview/multiview_plan.cpp engine/kinds/multiview/multiview_kind.cpp engine/kinds/multiview/multiview_registration.cpp
  engine/kinds/sensor/sensor_plan.cpp engine/kinds/sensor/sensor_analysis.cpp engine/kinds/sensor/sensor_store.cpp
  engine/kinds/sensor/sensor_kind.cpp engine/kinds/sensor/sensor_registration.cpp)
target_link_libraries(flarerig_engine PUBLIC flarerig_capture flarerig_ghost_store flarerig_drivers PRIVATE flarerig_warnings)

# The socket API and the flarerigd binary.
add_library(flarerig_api STATIC api/json_line_server.cpp api/engine_api.cpp api/request_line.cpp)
target_link_libraries(flarerig_api PUBLIC flarerig_engine nlohmann_json::nlohmann_json PRIVATE spdlog::spdlog flarerig_warnings)

add_executable(flarerigd flarerigd/main.cpp flarerigd/root_lock.cpp)
target_link_libraries(flarerigd PRIVATE flarerig_api flarerig_backends CLI11::CLI11 spdlog::spdlog flarerig_warnings)
if(SYSTEMD_FOUND)
  target_link_libraries(flarerigd PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(flarerigd PRIVATE FLARERIG_WITH_SYSTEMD=1)
endif()

# Dataset tools on top of the catalogue: export for training, metrics on pairs.
add_library(flarerig_dataset STATIC dataset/export.cpp dataset/export_folder.cpp dataset/export_paths.cpp dataset/export_tiles.cpp dataset/export_views.cpp dataset/pair_metrics.cpp
  dataset/predictions.cpp dataset/flare7k_metrics.cpp dataset/flare7k_masks.cpp dataset/eval_flare7k.cpp)
target_link_libraries(flarerig_dataset PUBLIC flarerig_catalog flarerig_analysis PRIVATE flarerig_warnings)

# Flare data generation the paper's way (`flarerig synth`): templates (Flare7K folder or the physics sim),
# variants base / r / rp / mr / mrp, composition in linear light with Flare7K's augmentations.
add_library(flarerig_synth STATIC synth/synth_types.cpp synth/templates_folder.cpp synth/templates_sim.cpp synth/layout.cpp
  synth/templates_catalog.cpp synth/template_extraction.cpp synth/catalog_ghosts.cpp synth/backgrounds_folder.cpp synth/backgrounds_catalog.cpp synth/share_radius.cpp synth/compose.cpp synth/synth_context.cpp synth/synth_run.cpp synth/synth_merge.cpp synth/preview.cpp)
target_link_libraries(flarerig_synth PUBLIC flarerig_core flarerig_catalog flarerig_shared_catalog flarerig_optics nlohmann_json::nlohmann_json PRIVATE flarerig_warnings)

# flarerigd --http: the operator page (web/, embedded at build time) and the HTTP API over the same handler.
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)
set(FLARERIG_WEB_FILES index.html app.js app.css)
list(TRANSFORM FLARERIG_WEB_FILES PREPEND ${CMAKE_SOURCE_DIR}/web/ OUTPUT_VARIABLE FLARERIG_WEB_DEPS)
string(REPLACE ";" "," FLARERIG_WEB_LIST "${FLARERIG_WEB_FILES}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -DDIR=${CMAKE_SOURCE_DIR}/web
    -DFILES=${FLARERIG_WEB_LIST} -P ${CMAKE_SOURCE_DIR}/web/embed_assets.cmake
  DEPENDS ${FLARERIG_WEB_DEPS} ${CMAKE_SOURCE_DIR}/web/embed_assets.cmake
  COMMENT "Embedding the operator page (web/)" VERBATIM)
# Thumbnails (ROOT/.cache/thumbs) and the session report: the page and `flarerig report` share them.
add_library(flarerig_web_report STATIC http/thumbnails.cpp http/report_html.cpp)
target_link_libraries(flarerig_web_report PUBLIC flarerig_catalog flarerig_shared_catalog flarerig_analysis OpenSSL::Crypto fmt::fmt PRIVATE flarerig_warnings)
add_library(flarerig_http STATIC http/http_auth.cpp http/event_hub.cpp http/http_transport.cpp http/http_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_link_libraries(flarerig_http PUBLIC flarerig_api flarerig_web_report PkgConfig::MICROHTTPD OpenSSL::Crypto fmt::fmt PRIVATE flarerig_warnings)
target_link_libraries(flarerigd PRIVATE flarerig_http)

# The shared (lab) catalogue on PostgreSQL: its schema, `catalog sync` from a rig's SQLite catalogue, pair
# queries across rigs (docs/lab.md). Its SQL runs on flarerig_catalog's libpq connection (pg_native_query.h).
add_library(flarerig_shared_catalog STATIC catalog/pg/shared_schema.cpp catalog/pg/shared_catalog.cpp catalog/pg/rig_identity.cpp
  catalog/pg/shared_sync.cpp catalog/pg/shared_queries.cpp catalog/pg/shared_stats.cpp catalog/pg/file_copy.cpp
  catalog/pg/rig_catalog.cpp catalog/pg/rig_reader.cpp)
target_link_libraries(flarerig_shared_catalog PUBLIC flarerig_catalog PRIVATE PkgConfig::LIBPQ flarerig_warnings)
# `export --catalog`: the single-root export fed by the shared catalogue's rows.
add_library(flarerig_shared_export STATIC dataset/export_shared.cpp)
target_link_libraries(flarerig_shared_export PUBLIC flarerig_shared_catalog flarerig_dataset PRIVATE flarerig_warnings)
