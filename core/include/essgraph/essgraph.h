// Everything core offers, stage by stage: include this, or the one header of the stage you use.
#pragma once

#include "essgraph/base/status.h"

#include "essgraph/util/file_util.h"
#include "essgraph/util/ids.h"
#include "essgraph/base/status.h"

#include "essgraph/data/body.h"
#include "essgraph/data/builtin.h"
#include "essgraph/data/bvh.h"
#include "essgraph/data/dataset.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/data/retarget.h"
#include "essgraph/data/skeleton.h"

#include "essgraph/metric/distance_matrix.h"
#include "essgraph/metric/pose_distance.h"

#include "essgraph/graph/essential_graph.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/graph/graph_build.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/graph/graph_stats.h"
#include "essgraph/graph/transitions.h"

#include "essgraph/synth/constraints.h"
#include "essgraph/synth/interpolation.h"
#include "essgraph/synth/motion_stream.h"
#include "essgraph/synth/poisson.h"
#include "essgraph/synth/resolve_constraints.h"
#include "essgraph/synth/synthesis.h"

