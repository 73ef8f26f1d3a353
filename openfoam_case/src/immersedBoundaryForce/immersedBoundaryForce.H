/*---------------------------------------------------------------------------*\
  erosim: immersed-boundary force for pimpleFoam (OpenFOAM v1912)
-------------------------------------------------------------------------------
Class
    Foam::fv::immersedBoundaryForce

Group
    grpFvOptionsSources

Description
    Multidirect immersed-boundary forcing (Luo et al.; thesis eqs. 3.37-3.40) at
    Lagrangian markers with the three-point regularized delta of Roma, Peskin &
    Berger (J. Comput. Phys. 153, 1999; see deltaStencil.H).

    Each time step, in constrain() on the assembled momentum matrix (so before the
    momentum predictor and the pressure equation):
      1. predicted velocity without the IBM force u* (3.32): the momentum predictor
         solved on a copy of the matrix (predictor solve), or one Jacobi sweep
         rA (H - grad p) (predictor jacobi, cheaper, less exact);
      2. s = 1..nIterations: interpolate u* to the markers, U_l* = sum u* delta dV
         (3.37); F_l = (U_l - U_l*)/dt (3.38); spread f = sum F_l delta dV_l (3.39);
         u* += dt f (3.40); du = dt sum f;
      3. the source A du / V enters the matrix (A: the assembled momentum operator,
         applied with its own cyclic and processor coupling), so that the implicit
         predictor gives exactly u* + du (3.33) and the pressure equation, through
         H, projects that velocity (3.34-3.35). A plain source f would be amplified
         by the implicit viscous operator (by about 2 at Re 20) and go unstable.
      4. U is left at u* + du (initialGuess predicted): the solver's own momentum
         predictor starts from its answer and is converged as it starts (no sweep,
         or one where u* stopped just under the tolerance); initialGuess previous
         restores the previous U, from which that solve iterates again.
    Steps 2 and 3 touch only the stencil cells and their neighbours (the spreading
    writes to the stencil cells, ibm::stencilOperator applies A there), never the
    whole mesh.
    The force the fluid exerts on the body is the reaction of the source actually
    added: marker l's share -dt F_l dV_l (A 1)_l, which for backward time stepping
    is about -1.5 F_l dV_l.

    The kernel conserves force and torque only on uniform cubic cells: the option
    refuses a mesh whose cells are not cubes of one size where the markers are
    (ibm::deltaStencil, which also holds the stencils, the interpolation and the
    spreading).

    A marker's active flag says what it holds: 0 nothing (off), 1 all three
    velocity components, 2 the tangential ones only (x and y; the wall-normal z left
    free: a plate's interior held in its own plane but open to wall-normal motion,
    the coupler's [coupling] held_interior_components = "tangential").

    Markers come from a file (a MARKERS payload of the exchange protocol; a rigid or
    translating body) or from the erosim coupler each coupling window (socket or
    file buffers, see couplerLink.H and PROTOCOL.md). Markers move with their
    velocity during a window. Window-averaged marker forces go back to the coupler;
    every step the total force and the no-slip residual are written to
    postProcessing/<name>/forces.dat (ibm::markerWindow), with the master's wall
    seconds in each part of the option (ibm::stepTimers: predictor, stencil,
    iterations, source, exchange, wait, scatter).

    baseWalls names the wall patches under the body (a plate's bottomWall): the
    fluid between a body's surface markers and such a wall is the model's, not the
    flow's, and what it passes to the wall is part of the flow's drag on the body
    that the markers' reaction alone does not show (with the fluid inside a plate
    free, the markers' kernel pushes it backwards and the wall holds it: the
    markers then carry more than the flow exerts, the wall the difference). Each
    step the option adds up the viscous drag of the fluid on these patches, the
    tangential part of -nu snGrad(U) |S_f| (the laminar viscosity of
    constant/transportProperties: the project's flows are resolved, not
    modelled), per unit density like the marker forces; it is written with the
    step's record and its window mean goes to the coupler with the forces. The
    markers plus this drag are the flow's whole drag on the lower boundary.

    MPI: every rank holds all markers; each interpolation is one combine-reduce of
    the marker array, each spreading is local, so a multidirect iteration costs one
    collective call whatever the number of markers.

Usage
    In constant/fvOptions:
    \verbatim
    ibm
    {
        type            immersedBoundaryForce;
        active          yes;
        fields          (U);
        nIterations     3;                      // multidirect iterations
        markerSource    file;                   // file | coupler
        markerFile      "constant/ibmMarkers";  // for markerSource file
        periodic        (1 1 0);                // periodic directions (cyclic)
        initialGuess    predicted;              // predicted | previous
        baseWalls       (bottomWall);           // walls under the body (drag)
        coupling                                // for markerSource coupler
        {
            transport   socket;                 // socket | file
            address     "/tmp/erosim/fluid.sock";
            timeout     600;
        }
    }
    \endverbatim

    Where:
    \table
        Property     | Description                          | Required | Default
        fields       | velocity field                       | yes      |
        nIterations  | multidirect iterations N_s           | no       | 3
        markerSource | file or coupler                      | yes      |
        markerFile   | MARKERS payload file                 | file     |
        periodic     | 1 for periodic x, y, z               | no       | (1 1 0)
        residual     | compute max no-slip residual         | no       | yes
        predictor    | solve or jacobi (u* of step 1)       | no       | solve
        initialGuess | predicted or previous (step 4)       | no       | predicted
        baseWalls    | wall patches under the body          | no       | ()
        log          | a line per step in the solver's log  | no       | no
        coupling     | link dictionary                      | coupler  |
    \endtable

SourceFiles
    immersedBoundaryForce.C
    markerWindow.C      (markers, window sums, exchange, force record)
    stepTimers.H        (wall-clock seconds of the option's parts)
    deltaStencil.C      (uniform lattice, stencils, interpolation, spreading)
    stencilOperator.C   (the momentum operator on the stencil cells)
    couplerLink.C    (frames over a socket or file buffers)
    couplerMessages.C   (HELLO, MARKERS, FORCES payloads)

\*---------------------------------------------------------------------------*/

#ifndef immersedBoundaryForce_H
#define immersedBoundaryForce_H

#include "fvOption.H"
#include "volFields.H"
#include "markerWindow.H"
#include "deltaStencil.H"
#include "stencilOperator.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace fv
{

/*---------------------------------------------------------------------------*\
                   Class immersedBoundaryForce Declaration
\*---------------------------------------------------------------------------*/

class immersedBoundaryForce
:
    public option
{
    // Private Data

        //- Multidirect iterations
        label nIterations_;

        //- file or coupler
        word markerSource_;

        //- Marker file (markerSource file)
        fileName markerFile_;

        //- Compute the no-slip residual after the iterations
        bool computeResidual_;

        //- u* from a momentum solve without the IBM force (else one Jacobi sweep)
        bool exactPredictor_;

        //- Leave U = u* + du for the solver's momentum predictor (else the
        //  previous U)
        bool predictedGuess_;

        //- A line in the solver's log each step
        bool log_;

        //- The wall patches under the body whose drag is recorded (baseWalls)
        labelList basePatches_;

        //- The markers, the window sums, the exchange with the coupler and
        //  the force record
        ibm::markerWindow markers_;

        //- The uniform lattice and the markers' delta stencils on it
        ibm::deltaStencil stencil_;

        //- The momentum operator on the stencil cells (the source A du/V and
        //  the row sums A 1/V)
        ibm::stencilOperator operator_;


    // Private Member Functions

        //- The fluid's viscous drag on the base walls, tangential, summed over
        //  all ranks (per unit density)
        vector baseDrag(const volVectorField& U) const;

        //- Step 1: u* without the IBM force, in U after a momentum solve (the previous U
        //  kept in Uprevious for the guess) or one Jacobi sweep in Ujacobi; returns u*
        vectorField& predict
        (
            fvMatrix<vector>& eqn,
            vectorField& Uprevious,
            vectorField& Ujacobi
        ) const;

        //- Step 2: the multidirect iterations on u* (3.37-3.40), summing the stencil
        //  cells' du and the markers' F; returns the no-slip residual (0 unless computed)
        scalar multidirect
        (
            vectorField& Ustar,
            const scalar dt,
            vectorField& du,
            vectorField& Fm
        );

        //- Step 3: the source A du / V into the equation; returns the row sums A 1 / V
        vectorField addSource(fvMatrix<vector>& eqn, const vectorField& du);

        //- The solver's initial guess left in U (u* + du, or the previous U)
        void leaveGuess
        (
            volVectorField& U,
            const vectorField& Uprevious,
            const vectorField& Ujacobi
        ) const;

        //- The force of the fluid on the body per marker
        vectorField reaction
        (
            const vectorField& Fm,
            const vectorField& rowSum,
            const scalar dt
        ) const;

        //- No copy
        immersedBoundaryForce(const immersedBoundaryForce&) = delete;
        void operator=(const immersedBoundaryForce&) = delete;


public:

    //- Runtime type information
    TypeName("immersedBoundaryForce");


    // Constructors

        immersedBoundaryForce
        (
            const word& name,
            const word& modelType,
            const dictionary& dict,
            const fvMesh& mesh
        );


    //- Destructor: the marker window sends the last window and BYE to the
    //  coupler
    virtual ~immersedBoundaryForce() = default;


    // Member Functions

        //- Apply the multidirect forcing to the momentum matrix
        virtual void constrain(fvMatrix<vector>& eqn, const label fieldi);

        //- Read the dictionary
        virtual bool read(const dictionary& dict);
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace fv
} // End namespace Foam

#endif

// ************************************************************************* //
