# The composition roots' shared half: the registry of every real driver and every sim, and the rigs built
# from it. flarerigd's main (daemon/flarerigd) and the CLI compose rigs with it and hand them to the engine;
# product code (drivers/, daemon/, cli/ apart from its commands) never links it or includes mocks/.
add_library(flarerig_backends STATIC backends.cpp)
target_link_libraries(flarerig_backends PUBLIC flarerig_drivers flarerig_sim flarerig_firmware_sim PRIVATE flarerig_warnings)
