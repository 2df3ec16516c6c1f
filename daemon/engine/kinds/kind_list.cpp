// The one registration of every session kind: a new kind is its folder under kinds/ and one line here.
// Restore looks for an open record in this order.
#include <vector>

#include "daemon/engine/kind_registry.h"

namespace flarerig {

KindRegistration capture_registration();      // kinds/capture/
KindRegistration calibration_registration();  // kinds/calibration/
KindRegistration multiview_registration();    // kinds/multiview/
KindRegistration sensor_registration();       // kinds/sensor/

std::vector<KindRegistration> registered_kinds() {
  return {capture_registration(), calibration_registration(), multiview_registration(), sensor_registration()};
}

}  // namespace flarerig
