#include "essgraph/graph/graph_load.h"

#include <system_error>

#include "essgraph/graph/graph_file.h"

namespace essgraph {

Status CheckGraphMatchesDataset(const BuiltGraph& g, const Dataset& ds, const GraphParams& params) {
  return CheckGraphMatches(g, DatasetContentHash(ds), ds.clip_frame_counts(), params);
}

StatusOr<LoadedGraph> LoadOrBuildGraph(const Dataset& ds, const std::filesystem::path& file,
                                       const LoadOrBuildOptions& opt) {
  LoadedGraph out;
  std::error_code ec;
  if (opt.reuse_file && std::filesystem::exists(file, ec)) {
    StatusOr<BuiltGraph> g = ReadGraphFile(file);
    if (!g.ok()) {
      out.file_refused = g.status();
    } else if (Status st = CheckGraphMatches(*g, opt.dataset_hash ? *opt.dataset_hash : DatasetContentHash(ds),
                                             ds.clip_frame_counts(), opt.build.params);
               !st.ok()) {
      out.file_refused = st;
    } else {
      out.graph = std::move(*g);
      out.from_file = true;
      return out;
    }
  }
  const Status why = !opt.reuse_file || !out.file_refused.ok() ? out.file_refused : NotFoundError("no such file");
  if (!opt.build_if_needed) return FailedPreconditionError(file.string() + " cannot be used: " + why.ToString());
  if (opt.before_build) opt.before_build(why);
  ESSGRAPH_ASSIGN_OR_RETURN(out.graph, BuildGraph(ds, opt.build));
  out.graph.dataset_source = opt.dataset_source;
  if (opt.write) {
    if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
    out.write_status = WriteGraphFile(out.graph, file);
  }
  return out;
}

}  // namespace essgraph
