// tetstream — the pipeline (refine_stream.h) for the library's own two
// criteria, compiled once, in refine_stream_instances.cpp: the refine job,
// the dataset job and the marks' rounds include this instead of compiling
// the pipeline each (it is their build's largest part, and under the
// sanitizers minutes of it).
#pragma once

#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/stream/refine_stream.h"

namespace tetstream::detail {

extern template StreamResult refine_stream_any<FieldCriterion>(TetsReader&, const FieldCriterion&, AnySink&,
                                                               const StreamSettings&);
extern template StreamResult refine_stream_any<AnalyticSphereCriterion>(TetsReader&, const AnalyticSphereCriterion&,
                                                                        AnySink&, const StreamSettings&);

}  // namespace tetstream::detail
