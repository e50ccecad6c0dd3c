// tetstream — the pipeline's instances for the library's criteria; see
// refine_stream_instances.h.
#include "refine_stream_instances.h"

namespace tetstream::detail {

template StreamResult refine_stream_any<FieldCriterion>(TetsReader&, const FieldCriterion&, AnySink&,
                                                        const StreamSettings&);
template StreamResult refine_stream_any<AnalyticSphereCriterion>(TetsReader&, const AnalyticSphereCriterion&, AnySink&,
                                                                 const StreamSettings&);

}  // namespace tetstream::detail
