/*---------------------------------------------------------------------------*\
  erosim: regularized delta stencils of the immersed-boundary markers
-------------------------------------------------------------------------------
Class
    Foam::ibm::deltaStencil

Description
    The markers' view of the Eulerian mesh for the immersedBoundaryForce option:
    the uniform lattice the mesh must be where the markers are, each marker's
    stencil of cells with the weights of the regularized delta function, and the
    two transfers between cells and markers built on them:

      interpolate  U_l = sum_ijk u_ijk delta(x_ijk - X_l) dV          (3.37)
      spread       f_ijk = sum_l F_l delta(x_ijk - X_l) dV_l          (3.39)

    delta(x) = phi(x/dx) phi(y/dx) phi(z/dx)/dx^3 with the three-point kernel of
    Roma, Peskin & Berger (An adaptive version of the immersed boundary method,
    J. Comput. Phys. 153, 509-534, 1999):

      phi(r) = (1 + sqrt(1 - 3 r^2))/3                  |r| <= 1/2
               (5 - 3|r| - sqrt(1 - 3 (1 - |r|)^2))/6   1/2 <= |r| <= 3/2
               0                                        otherwise

    whose sums over the lattice are, for every shift of it, sum phi = 1,
    sum r phi = 0 and sum phi^2 = 1/2. Interpolation and spreading are then
    adjoint and conserve force and torque, but only on cubic cells of one size:
    checkLattice() refuses a mesh that is not such a lattice near the markers
    (FatalError naming the cell). The check covers a box around the markers with
    a margin and is redone only when the markers leave the box checked last.

    The stencils cover a few cells of the mesh: cells() lists the local ones (in the
    order the stencils first reach them) and the spreading writes to a field on
    them only, so that the forcing never sweeps the whole mesh.

    MPI: each rank keeps the stencils of its own cells; interpolate() sums over
    the ranks (one combine-reduce of the marker array), spread() is local.

SourceFiles
    deltaStencil.C
    deltaStencilTemplates.C

\*---------------------------------------------------------------------------*/

#ifndef deltaStencil_H
#define deltaStencil_H

#include "fvMesh.H"
#include "boundBox.H"
#include "vectorField.H"
#include "labelList.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

/*---------------------------------------------------------------------------*\
                        Class deltaStencil Declaration
\*---------------------------------------------------------------------------*/

class deltaStencil
{
    // Private Data

        //- Name of the owning option (messages)
        const word name_;

        //- The mesh
        const fvMesh& mesh_;

        //- Periodic directions (1: periodic)
        Vector<label> periodic_;


    // Lattice of the uniform mesh

        //- Lower corner of the mesh bounding box
        point origin_;

        //- Cell size (-1 before the first check)
        scalar dx_;

        //- Global cells per direction
        Vector<label> nCells_;

        //- Local cell of each lattice index in the checked region (-1: not here)
        labelList localIndex_;

        //- Lattice index box of localIndex_
        Vector<label> boxMin_, boxSize_;

        //- Region where the mesh has been checked to be uniform and cubic
        boundBox checkedBox_;


    // Stencils of the current step (CSR: offsets, slots in cells_, weights)

        labelList stencilStart_, stencilSlot_;
        scalarField stencilWeight_;

        //- The local cells of the stencils, each once
        labelList cells_;

        //- Slot of each local cell in cells_ (-1: in no stencil)
        labelList slotOf_;


    // Private Member Functions

        //- Markers the stencils were built for
        label nMarkers() const
        {
            return stencilStart_.empty() ? 0 : stencilStart_.size() - 1;
        }

        //- The cells whose centres lie in region, refused unless cubes of one size;
        //  hMin: the smallest cell size (over every rank)
        DynamicList<label> uniformCells(const boundBox& region, scalar& hMin) const;

        //- The lattice indices of cells, and the local index of the box they span
        void indexCells(const labelUList& cells);

        //- No copy
        deltaStencil(const deltaStencil&) = delete;
        void operator=(const deltaStencil&) = delete;


public:

    // Constructors

        //- Construct for the option of this name on this mesh, with no lattice yet
        deltaStencil(const word& name, const fvMesh& mesh);


    // Member Functions

        //- Roma-Peskin-Berger three-point kernel phi, r in cell sizes
        static scalar kernel(const scalar r);

        //- Set the periodic directions
        void setPeriodic(const Vector<label>& periodic);

        //- Cell size of the lattice
        scalar dx() const
        {
            return dx_;
        }

        //- Bring positions back into the box along the periodic directions
        //  (the lattice of the last check; no change before the first)
        void wrapPeriodic(vectorField& X) const;

        //- Lattice (origin, dx, counts) and the uniform-mesh check around the
        //  active markers, unless the region checked last still holds them
        void checkLattice(const vectorField& X, const labelList& active);

        //- Stencils of the active markers on the local cells
        void build(const vectorField& X, const labelList& active);

        //- The local cells of the stencils, each once (those of the last build)
        const labelList& cells() const
        {
            return cells_;
        }

        //- Interpolate a cell field to the markers (summed over ranks), (3.37)
        template<class Type>
        tmp<Field<Type>> interpolate(const Field<Type>& cellValues) const;

        //- Interpolate a field given on cells() to the markers (summed over
        //  ranks), (3.37)
        template<class Type>
        tmp<Field<Type>> interpolateFromStencilCells
        (
            const Field<Type>& stencilCellValues
        ) const;

        //- Spread marker forces per unit volume to the stencil cells, (3.39):
        //  stencilCellForce += sum_l F_l delta dV_l, on cells() (sized as it)
        void spread
        (
            const vectorField& markerForce,
            const scalarField& markerVolume,
            vectorField& stencilCellForce
        ) const;
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace ibm
} // End namespace Foam

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#ifdef NoRepository
    #include "deltaStencilTemplates.C"
#endif

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

#endif

// ************************************************************************* //
