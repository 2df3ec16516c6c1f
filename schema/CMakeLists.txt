# Embeds the SQL migrations into the binary at build time.
file(GLOB FLARERIG_SQL CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/[0-9][0-9][0-9][0-9]_*.sql)
set(FLARERIG_MIGRATIONS_CPP ${CMAKE_BINARY_DIR}/generated/migrations_embedded.cpp CACHE INTERNAL "")
add_custom_command(
  OUTPUT ${FLARERIG_MIGRATIONS_CPP}
  COMMAND ${CMAKE_COMMAND} -DSCHEMA_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DOUTPUT=${FLARERIG_MIGRATIONS_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${FLARERIG_SQL} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding schema migrations")
add_custom_target(flarerig_schema DEPENDS ${FLARERIG_MIGRATIONS_CPP})
