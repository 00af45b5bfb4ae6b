#pragma once
// Which problems of a dataset a run covers: regrun's `--problems 1,4-7,10` selection and its
// `--shard I/N` slice (the positions p % N == I of the selected list, docs/cluster.md). regrun
// records both in method.json; regeval scores a results folder over exactly these problems.
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "synthreg/problems_io.hpp"
#include "synthreg/shard.hpp"

namespace synthreg {

/// "1,4-7,10" → the ids. Throws synthreg::Error starting with `option` on a malformed list.
[[nodiscard]] std::set<std::uint64_t> parse_problem_selection(const std::string& text, const std::string& option = "--problems");

/// The problems of `problems` (problems.csv's order) that a run with this selection (empty:
/// all) and shard covers. Ids of the selection that are not problems are returned in `absent`.
[[nodiscard]] std::vector<Problem> select_problems(const std::vector<Problem>& problems, const std::set<std::uint64_t>& selection,
                                                   const std::optional<Shard>& shard, std::vector<std::uint64_t>* absent = nullptr);

}  // namespace synthreg
