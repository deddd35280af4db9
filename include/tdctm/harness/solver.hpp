#pragma once
namespace tdctm::harness {
class Registry;
void register_builtin_solvers(Registry& r);
}  // namespace tdctm::harness
