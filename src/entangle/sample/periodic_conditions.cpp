#include <stdexcept>
#include <string>

#include "entangle/sample/sample.hpp"

namespace entangle::sample {

std::vector<model::FibreLink> fibre_links(const Sample& sample) {
  std::vector<model::FibreLink> links;
  for (const EndPair& p : sample.pairs) {
    // a is on the upper face: b's fibre, shifted by +e_axis, continues it, and conversely.
    const Eigen::Vector3i up = Eigen::Vector3i::Unit(p.axis);
    if (p.a.end == 1 && p.b.end == 0) {
      links.push_back({p.a.fibre, p.b.fibre, up});
    } else if (p.a.end == 0 && p.b.end == 1) {
      links.push_back({p.b.fibre, p.a.fibre, Eigen::Vector3i(-up)});
    } else {
      throw std::invalid_argument("the pair of fibres " + std::to_string(p.a.fibre) + " and " +
                                  std::to_string(p.b.fibre) +
                                  " joins two starts or two ends: a pair must join the end of "
                                  "one fibre to the start of another");
    }
  }
  return links;
}

model::Periodicity periodic_conditions(const Sample& sample, const model::FibreModel& model,
                                       int axis, double strain) {
  model::Periodicity p;
  p.box.initial = sample.box;
  p.box.axis = axis;
  p.box.strain = strain;
  auto node_of = [&](const FibreEnd& e) {
    const model::Fibre& f = model.fibres()[static_cast<std::size_t>(e.fibre)];
    return e.end == 0 ? f.first_node : f.first_node + f.n_nodes - 1;
  };
  for (const EndPair& pair : sample.pairs)
    p.ties.push_back({node_of(pair.a), node_of(pair.b), pair.axis});
  return p;
}

} // namespace entangle::sample
