/*---------------------------------------------------------------------------*\
  erosim: immersed-boundary force for pimpleFoam (OpenFOAM v1912)
-------------------------------------------------------------------------------
Class
    Foam::fv::immersedBoundaryForce

Group
    grpFvOptionsSources

Description
    Multidirect immersed-boundary forcing (Luo et al.; thesis eqs. 3.37-3.40) at
    Lagrangian markers with the Roma-Peskin-Berger three-point regularized delta.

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
    The force the fluid exerts on the body is the reaction of the source actually
    added: marker l's share -dt F_l dV_l (A 1)_l, which for backward time stepping
    is about -1.5 F_l dV_l.

    The kernel conserves force and torque only on uniform cubic cells: the option
    refuses a mesh whose cells are not cubes of one size where the markers are.

    Markers come from a file (a MARKERS payload of the exchange protocol; a rigid or
    translating body) or from the erosim coupler each coupling window (socket or
    file buffers, see couplerChannel.H and PROTOCOL.md). Markers move with their
    velocity during a window. Window-averaged marker forces go back to the coupler;
    every step the total force and the no-slip residual are written to
    postProcessing/<name>/forces.dat.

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
        coupling     | channel dictionary                   | coupler  |
    \endtable

SourceFiles
    immersedBoundaryForce.C

\*---------------------------------------------------------------------------*/

#ifndef immersedBoundaryForce_H
#define immersedBoundaryForce_H

#include "fvOption.H"
#include "volFields.H"
#include "OFstream.H"
#include "couplerChannel.H"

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
    // Settings

        //- Multidirect iterations
        label nIterations_;

        //- file or coupler
        word markerSource_;

        //- Marker file (markerSource file)
        fileName markerFile_;

        //- Periodic directions
        Vector<label> periodic_;

        //- Compute the no-slip residual after the iterations
        bool computeResidual_;

        //- u* from a momentum solve without the IBM force (else one Jacobi sweep)
        bool exactPredictor_;


    // Markers (identical on every rank)

        //- Positions at the start of the window
        vectorField X0_;

        //- Target (marker) velocities
        vectorField Um_;

        //- Marker volumes
        scalarField dVm_;

        //- Active flags (0: eroded or switched off)
        labelList active_;

        //- Time at the start of the window
        scalar windowStart_;

        //- Steps per window (coupler)
        label windowSteps_;


    // Lattice of the uniform mesh

        //- Lower corner of the mesh bounding box
        point origin_;

        //- Cell size
        scalar dx_;

        //- Global cells per direction
        Vector<label> nCells_;

        //- Local cell of each lattice index in the checked region (-1: not here)
        labelList localIndex_;

        //- Lattice index box of localIndex_
        Vector<label> boxMin_, boxSize_;

        //- Region where the mesh has been checked to be uniform and cubic
        boundBox checkedBox_;


    // Step and window state

        //- Time index of the last constrain() call
        label lastTimeIndex_;

        //- Steps done in the current window
        label stepInWindow_;

        //- Force on the body per marker (-F_l dV_l), last step
        vectorField stepForce_;

        //- Time integral of the force per marker in this window
        vectorField windowForce_;

        //- Time covered by windowForce_
        scalar windowTime_;

        //- No-slip residual: last step, and maximum in the window
        scalar stepResidual_, windowResidual_;

        //- Stencils of the current step (CSR: offsets, local cells, weights)
        labelList stencilStart_, stencilCell_;
        scalarField stencilWeight_;

        //- Exchange with the coupler (master only)
        autoPtr<ibm::couplerChannel> channel_;

        //- postProcessing/<name>/forces.dat (master only)
        autoPtr<OFstream> forceFile_;


    // Private Member Functions

        //- Roma-Peskin-Berger three-point kernel, r in cell sizes
        static scalar kernel(const scalar r);

        //- Set the markers from a MARKERS payload (all ranks)
        void setMarkers(const std::vector<char>& payload);

        //- Read markerFile_ on the master and send to all ranks
        void readMarkerFile();

        //- Close the previous step, exchange at window ends
        void beginStep();

        //- Send the window's forces to the coupler and receive the next markers
        void exchange(bool withForces);

        //- Mesh lattice (origin, dx, counts) and the uniform-mesh check
        void checkLattice(const vectorField& X);

        //- Marker positions at the current time (periodic wrap)
        tmp<vectorField> positions() const;

        //- Stencils of all markers on the local cells
        void buildStencils(const vectorField& X);

        //- Interpolate a cell field to the markers (summed over ranks)
        template<class Type>
        tmp<Field<Type>> interpolate(const Field<Type>& cellValues) const;

        //- Send the window-mean forces (final: the run ends after this window)
        void sendForces(const bool final, const scalar time);

        //- Spread marker forces per unit volume to the cells (local)
        void spread(const vectorField& markerForce, vectorField& cellForce) const;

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


    //- Destructor: sends the last window and BYE to the coupler
    virtual ~immersedBoundaryForce();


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
