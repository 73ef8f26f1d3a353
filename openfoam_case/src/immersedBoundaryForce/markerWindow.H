/*---------------------------------------------------------------------------*\
  erosim: the immersed-boundary markers of one coupling window
-------------------------------------------------------------------------------
Class
    Foam::ibm::markerWindow

Description
    The Lagrangian markers of the immersedBoundaryForce option and what it owes
    the coupler for them, window by window:

      - the markers (positions at the window's start, target velocities,
        volumes, active flags), identical on every rank, from a marker file (a
        MARKERS payload: a rigid or translating body) or from the coupler;
      - their positions during the window, X_l(t) = X_l0 + U_l (t - t_0);
      - the window sums: the time integral of each marker's force on the body,
        of the fluid's drag on the walls under the body (the option's
        baseWalls) and the largest no-slip residual over the window's steps;
      - the exchange with the coupler (master rank, couplerLink): HELLO at
        the start; at the end of every window FORCES (the window mean), then
        MARKERS for the next window or STOP (write and end after this step);
        at the end of the run the last window (if complete) and BYE. The other
        ranks wait for the master's exchange asleep (shareStop), not spinning
        in MPI, so the solid and the coupler have the cores meanwhile. A frame
        that breaks the protocol (markersReceiver: too long, a count that does
        not match its payload, NaN or Inf, another kind) ends the run with
        ERROR to the coupler and a FatalError naming the frame; in a parallel
        run the master's FatalError aborts every rank (MPI_Abort);
      - the force record postProcessing/<name>/forces.dat, one line per call
        of the option with active markers: time, total force on the body,
        no-slip residual, number of active markers, then the master's wall
        clock: clock_s (the start of this call, seconds since the option was
        built) and the seconds spent in each part of the option since the
        previous line (stepTimers.H: predictor, stencil, iterations, source,
        exchange, wait, scatter), then the drag on the base walls (base_Fx
        base_Fy base_Fz). A continued run (start time > 0) writes
        forces_<startTime>.dat instead, so that the earlier run's record is
        kept.
      - markers from a file: at every written time, every marker's force of
        that step with its position and active flag,
        postProcessing/<name>/markerForces_<time>.dat (the total split by
        marker, e.g. by layer of a plate; a coupled fluid sends them to the
        coupler instead).

    A step is opened by beginStep() (the first call of a time step closes the
    previous one into the window sums and exchanges at window ends) and closed
    by recordStep() with the step's marker forces.

SourceFiles
    markerWindow.C

\*---------------------------------------------------------------------------*/

#ifndef markerWindow_H
#define markerWindow_H

#include "fvMesh.H"
#include "OFstream.H"
#include "couplerLink.H"
#include "couplerMessages.H"
#include "stepTimers.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

/*---------------------------------------------------------------------------*\
                        Class markerWindow Declaration
\*---------------------------------------------------------------------------*/

class markerWindow
{
    // Private Data

        //- Name of the owning option (messages, postProcessing folder)
        const word name_;

        //- The mesh
        const fvMesh& mesh_;

        //- Markers come from the coupler (false: from a file, or after STOP)
        bool coupled_;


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


    // Step and window state

        //- Time index of the last beginStep() call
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

        //- The fluid's drag on the base walls: last step, and its time
        //  integral in this window
        vector stepBaseDrag_, windowBaseDrag_;

        //- Exchange with the coupler (master only)
        autoPtr<couplerLink> link_;

        //- The receive of MARKERS or STOP, with its bound on the markers
        //  (master only)
        autoPtr<markersReceiver> receiver_;

        //- postProcessing/<name>/forces.dat (master only)
        autoPtr<OFstream> forceFile_;

        //- Wall-clock seconds of the option's parts since the last record line
        stepTimers timers_;


    // Private Member Functions

        //- Take the markers of a MARKERS message (its fields are moved out)
        void setMarkers(markersMessage& markers);

        //- Send the markers from the master to all ranks
        void scatterMarkers();

        //- The master's stop flag to the other ranks, which wait for it
        //  asleep (a test every 0.2 ms) instead of in a broadcast that spins:
        //  while the master waits for the coupler, the solid and the coupler
        //  run on the same cores
        void shareStop(label& stop) const;

        //- Add the last step, of duration dt, to the window sums
        void addStep(const scalar dt);

        //- Send the window's forces to the coupler and receive the next markers
        void exchange(const bool withForces);

        //- Send the window-mean forces (final: the run ends after this window)
        void sendForces(const bool final, const scalar time);

        //- No copy
        markerWindow(const markerWindow&) = delete;
        void operator=(const markerWindow&) = delete;


public:

    // Constructors

        //- Construct for the option of this name on this mesh, with no markers
        markerWindow(const word& name, const fvMesh& mesh);


    //- Destructor: sends the last window, if complete, and BYE to the coupler
    ~markerWindow();


    // Member Functions

        // Sources of markers

            //- Read the markers from a MARKERS payload file (path relative to
            //  the case) on the master and send them to all ranks
            void readMarkerFile(const fileName& markerFile);

            //- Connect to the coupler (coupling dictionary, see couplerLink.H)
            //  and exchange HELLO; the markers come with the first step. The
            //  first window may bring at most 8 markers per mesh cell (a body
            //  of particles half the cell size filling the whole domain), every
            //  later one at most as many as the first: a frame announcing more
            //  is refused before anything is allocated for it. Markers must lie
            //  within the mesh's box grown by its size, move slower than 1e6 U0
            //  along every axis and have volumes from 0 to the mesh's
            void connect(const dictionary& coupling);

            //- Start the force record postProcessing/<name>/forces*.dat
            void openForceFile();


        // Steps

            //- Open a time step: the first call of a step closes the previous
            //  one and, at a window's end, exchanges with the coupler; every
            //  call (each outer corrector) starts the step's record at zero
            void beginStep();

            //- Marker positions at the current time (not wrapped periodically)
            tmp<vectorField> positions() const;

            //- Record the step: the force of the fluid on the body per marker,
            //  the no-slip residual, the fluid's drag on the base walls; writes
            //  the forces.dat line (and at written times the markers' forces)
            //  and returns the total force
            vector recordStep
            (
                const vectorField& force,
                const scalar residual,
                const label nActive,
                const vector& baseDrag
            );


        // Access

            //- The timers of the option's parts, written with each record line
            stepTimers& timers()
            {
                return timers_;
            }

            //- Number of markers
            label size() const
            {
                return X0_.size();
            }

            //- Number of active markers
            label nActive() const;

            //- Target (marker) velocities
            const vectorField& velocities() const
            {
                return Um_;
            }

            //- Marker volumes
            const scalarField& volumes() const
            {
                return dVm_;
            }

            //- Active flags
            const labelList& active() const
            {
                return active_;
            }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace ibm
} // End namespace Foam

#endif

// ************************************************************************* //
