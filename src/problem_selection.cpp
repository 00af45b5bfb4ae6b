#include "synthreg/problem_selection.hpp"

#include "synthreg/error.hpp"

namespace synthreg {

std::set<std::uint64_t> parse_problem_selection(const std::string& text, const std::string& option) {
  std::set<std::uint64_t> ids;
  std::size_t pos = 0;
  const auto number = [&](const std::string& s) -> std::uint64_t {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 18)
      throw Error(option + ": '" + s + "' is not a problem id");
    return std::stoull(s);
  };
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    const std::size_t dash = item.find('-');
    if (dash == std::string::npos) {
      ids.insert(number(item));
    } else {
      const std::uint64_t lo = number(item.substr(0, dash)), hi = number(item.substr(dash + 1));
      if (hi < lo) throw Error(option + ": range '" + item + "' is empty");
      if (hi - lo > 10'000'000) throw Error(option + ": range '" + item + "' is too large");
      for (std::uint64_t i = lo; i <= hi; ++i) ids.insert(i);
    }
    pos = comma + 1;
  }
  return ids;
}

std::vector<Problem> select_problems(const std::vector<Problem>& problems, const std::set<std::uint64_t>& selection,
                                     const std::optional<Shard>& shard, std::vector<std::uint64_t>* absent) {
  std::vector<Problem> chosen;
  std::set<std::uint64_t> present;
  for (const Problem& p : problems)
    if (selection.empty() || selection.count(p.id)) {
      chosen.push_back(p);
      present.insert(p.id);
    }
  if (absent != nullptr)
    for (const std::uint64_t id : selection)
      if (!present.count(id)) absent->push_back(id);
  if (!shard) return chosen;
  std::vector<Problem> mine;
  for (std::size_t i = 0; i < chosen.size(); ++i)
    if (shard->holds(i)) mine.push_back(chosen[i]);
  return mine;
}

}  // namespace synthreg
