#include "isph/version.h"

namespace isph {
const char *version() { return "0.1"; }
} // namespace isph
