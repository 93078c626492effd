#include "common/transport/test/fastdds_intraprocess.h"

#include <fastrtps/xmlparser/XMLProfileManager.h>

namespace lamem::testing {

void SetFastDdsIntraprocess(bool on) {
  eprosima::fastrtps::LibrarySettingsAttributes a;
  a.intraprocess_delivery = on ? eprosima::fastrtps::INTRAPROCESS_FULL : eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(a);
}

namespace {
const bool kIntraprocessOff = (SetFastDdsIntraprocess(false), true);
}  // namespace

}  // namespace lamem::testing
