/*---------------------------------------------------------------------------*\
  erosim: the momentum operator on the few cells of the marker stencils
-------------------------------------------------------------------------------
Class
    Foam::ibm::stencilOperator

Description
    The assembled momentum operator A of an fvVectorMatrix (its diagonal with the
    boundary coefficients, its off-diagonal coefficients and its coupling across
    cyclic and processor patches: what fvMatrix's operator& applies) for a field
    that is zero outside a few cells, without touching the rest of the mesh:

      apply    (A x)_c/V_c on every cell where it can be nonzero (the cells of x,
               their face neighbours and the cells across coupled patches),
               listed by rows();
      rowSums  (A 1)_c/V_c on the given cells.

    A x = (M & x) - (M & 0) with M & x = (A x - b)/V, fvMatrix's product, but at the
    cost of the cells' faces instead of three sweeps of the mesh; the two agree to
    round-off (that of b, which the difference carries and this leaves out).

    The immersedBoundaryForce option uses it for the source A du/V that makes the
    implicit predictor return u* + du, du being nonzero on the stencil cells only.

    MPI: apply() exchanges x on the processor patches (one evaluation of a field's
    coupled patches, every rank must call it); rowSums() is local.

Usage
    \verbatim
    ibm::stencilOperator A(mesh);
    const vectorField Adu(A.apply(eqn, cells, du));   // on A.rows()
    const vectorField rowSum(A.rowSums(eqn, cells));  // on cells
    \endverbatim

SourceFiles
    stencilOperator.C

\*---------------------------------------------------------------------------*/

#ifndef stencilOperator_H
#define stencilOperator_H

#include "fvMatrices.H"
#include "volFields.H"
#include "DynamicList.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

/*---------------------------------------------------------------------------*\
                       Class stencilOperator Declaration
\*---------------------------------------------------------------------------*/

class stencilOperator
{
    // Private Data

        //- The mesh
        const fvMesh& mesh_;

        //- x on its cells while apply() runs, zero elsewhere: its coupled
        //  patches give x across the cyclic and processor patches
        volVectorField scratch_;

        //- Slot of each local cell in rows_ (-1: none) while apply() runs
        labelList rowSlot_;

        //- The cells of the last apply()'s result
        DynamicList<label> rows_;


    // Private Member Functions

        //- The diagonal of the cell's row per component, with the boundary
        //  coefficients of its boundary faces (fvMatrix::addBoundaryDiag)
        static vector diagonal(const fvMatrix<vector>& eqn, const label celli);

        //- No copy
        stencilOperator(const stencilOperator&) = delete;
        void operator=(const stencilOperator&) = delete;


public:

    // Constructors

        //- Construct on the mesh
        explicit stencilOperator(const fvMesh& mesh);


    // Member Functions

        //- (A x)/V on rows(), for x given on the cells (zero elsewhere)
        tmp<vectorField> apply
        (
            const fvMatrix<vector>& eqn,
            const labelUList& cells,
            const vectorField& x
        );

        //- The cells of the last apply()'s result
        const labelList& rows() const
        {
            return rows_;
        }

        //- (A 1)/V on the cells: the row sums per component
        tmp<vectorField> rowSums
        (
            const fvMatrix<vector>& eqn,
            const labelUList& cells
        ) const;
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace ibm
} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
