/*---------------------------------------------------------------------------*\
  erosim: wall-clock timers of the immersed-boundary option's parts
-------------------------------------------------------------------------------
Class
    Foam::ibm::stepTimers

Description
    Wall-clock seconds (std::chrono::steady_clock) that the immersedBoundaryForce
    option spends in each of its parts, accumulated from one line of the force
    record to the next (markerWindow::recordStep writes and clears them), and the
    clock at the start of the call that writes the line, counted from the option's
    construction. Every rank keeps its own; the force record holds the master's.

    The parts, in the order of the record's columns:
      - predictor:  u* without the IBM force (the predictor solve or Jacobi sweep);
      - stencil:    marker positions, the lattice check and the delta stencils;
      - iterations: the multidirect interpolate/spread iterations and the residual;
      - source:     the matrix products that turn du into the source, the reaction;
      - exchange:   FORCES to the coupler and MARKERS (or STOP) from it, at a
                    window's end (master; includes wait);
      - wait:       of exchange, the time until the first bytes of the coupler's
                    frame arrived (the fluid idle while the coupler and the solid
                    work);
      - scatter:    the markers from the master to every rank (Pstream::scatter;
                    on the other ranks this is where they wait for the master).

    Timing only reads the clock: the forces do not depend on it.

\*---------------------------------------------------------------------------*/

#ifndef stepTimers_H
#define stepTimers_H

#include <chrono>

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

/*---------------------------------------------------------------------------*\
                        Class stepTimers Declaration
\*---------------------------------------------------------------------------*/

class stepTimers
{
public:

    //- The timed parts, in the order of the force record's columns
    enum part
    {
        predictor = 0,
        stencil,
        iterations,
        source,
        exchange,
        wait,
        scatter,
        nParts
    };

    //- Steady-clock time [s] (arbitrary origin)
    static double now()
    {
        using namespace std::chrono;
        return duration<double>(steady_clock::now().time_since_epoch()).count();
    }


private:

    //- now() at construction
    double origin_;

    //- now() at the start of the call that opened the current record line
    double callStart_;

    //- Accumulated seconds per part
    double seconds_[nParts];


public:

    //- Start the clock; every part at zero
    stepTimers()
    :
        origin_(now()),
        callStart_(origin_)
    {
        clear();
    }

    //- Every part at zero
    void clear()
    {
        for (double& s : seconds_)
        {
            s = 0;
        }
    }

    //- Mark the start of a call of the option
    void startCall()
    {
        callStart_ = now();
    }

    //- Add the time since since (a now() value) to the part; returns now()
    double lap(const part p, const double since)
    {
        const double t = now();
        seconds_[p] += t - since;
        return t;
    }

    //- Add seconds to the part
    void add(const part p, const double seconds)
    {
        seconds_[p] += seconds;
    }

    //- Seconds accumulated in the part
    double operator[](const part p) const
    {
        return seconds_[p];
    }

    //- Start of the last call marked, in seconds since construction
    double callClock() const
    {
        return callStart_ - origin_;
    }
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace ibm
} // End namespace Foam

#endif

// ************************************************************************* //
