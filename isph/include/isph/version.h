#pragma once
namespace isph {
const char *version();
} // namespace isph
