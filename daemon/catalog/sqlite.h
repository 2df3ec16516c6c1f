// Kept so that existing includes compile: the catalogue's database API is database.h (engine-neutral).
#pragma once
#include "daemon/catalog/database.h"
