#include "fe_common/support.hpp"

namespace flexloc::fe {

Options<ModalOptions> eigen_solver_options() {
    Options<ModalOptions> o;
    o.choice("eigen_solver", &ModalOptions::path,
             {{"auto", EigenPath::automatic}, {"dense", EigenPath::dense}, {"sparse", EigenPath::sparse}},
             "auto: dense up to dense_limit DOFs, else sparse shift-invert (Spectra)");
    o.integer("dense_limit", &ModalOptions::dense_limit, "largest model (free DOFs) the auto eigen solver treats densely")
        .at_least(1);
    return o;
}

}  // namespace flexloc::fe
