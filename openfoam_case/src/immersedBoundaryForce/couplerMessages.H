/*---------------------------------------------------------------------------*\
  erosim: payloads of the exchange protocol's frames (see PROTOCOL.md here)
-------------------------------------------------------------------------------
Class
    Foam::ibm::payloadError
    Foam::ibm::payloadWriter
    Foam::ibm::payloadReader
    Foam::ibm::helloMessage
    Foam::ibm::markersMessage
    Foam::ibm::markersReceiver
    Foam::ibm::forcesMessage

Description
    The messages the fluid speaks, packed and unpacked exactly as PROTOCOL.md
    writes them down (and as coupler/exchange/protocol.py, the Python end, does):

      HELLO    fluid -> coupler   role, ranks, time, name      (helloMessage)
      MARKERS  coupler -> fluid   the markers of the next window (markersMessage)
      FORCES   fluid -> coupler   the window-mean marker forces  (forcesMessage)

    Each message is one small class for the one direction the fluid needs:
    encode() for what it sends, decode() for what it receives. A payload that
    does not decode (the wrong size, a count that does not match it, more markers
    than expected, a NaN or Inf) throws a payloadError naming the message; the
    receiver turns it into its link's refusal (ERROR to the peer, then a
    FatalError). markersReceiver is that receiver for the markers: the one
    receive of MARKERS or STOP, with the bound on the number of markers, shared
    by the immersedBoundaryForce option and the ibmExchangeEcho utility, so both
    receive exactly alike. couplerLink carries the encoded bytes in frames.

SourceFiles
    couplerMessages.C

\*---------------------------------------------------------------------------*/

#ifndef couplerMessages_H
#define couplerMessages_H

#include "vectorField.H"
#include "scalarField.H"
#include "labelList.H"
#include "boundBox.H"
#include "couplerLink.H"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

//- A payload that does not decode: what is wrong with it, naming the message
class payloadError
:
    public std::runtime_error
{
public:

    explicit payloadError(const std::string& what)
    :
        std::runtime_error(what)
    {}
};


/*---------------------------------------------------------------------------*\
                        Class payloadWriter Declaration
\*---------------------------------------------------------------------------*/

//- Little-endian packing of a payload
class payloadWriter
{
    std::vector<char> bytes_;

public:

    void put(int32_t v);
    void put(double v);
    void put(const vector& v);
    void put(const UList<vector>& v);
    void putText(const std::string& s);

    const std::vector<char>& bytes() const { return bytes_; }

    //- Hand the packed bytes over (the writer is empty afterwards)
    std::vector<char> release() { return std::move(bytes_); }
};


/*---------------------------------------------------------------------------*\
                        Class payloadReader Declaration
\*---------------------------------------------------------------------------*/

//- Unpacking of a payload; a short payload throws a payloadError naming the message
class payloadReader
{
    const std::vector<char>& bytes_;
    size_t pos_;
    const char* what_;

    const char* take(size_t n);

public:

    payloadReader(const std::vector<char>& bytes, const char* what);

    int32_t getInt();
    double getDouble();
    void get(UList<vector>& v);
    void get(UList<scalar>& v);
    void get(UList<label>& v);
    size_t remaining() const { return bytes_.size() - pos_; }

    //- payloadError unless every byte was read
    void checkEnd() const;
};


/*---------------------------------------------------------------------------*\
                         Class helloMessage Declaration
\*---------------------------------------------------------------------------*/

//- HELLO (fluid -> coupler): who the sender is
class helloMessage
{
public:

    //- Role of the fluid (PROTOCOL.md: 1 fluid, 2 solid, 3 coupler)
    static constexpr int32_t roleFluid = 1;

    //- Sender's role
    int32_t role;

    //- MPI ranks of the sender
    int32_t ranks;

    //- Sender's time
    double time;

    //- Sender's name (UTF-8, the rest of the payload)
    std::string name;

    //- The payload
    std::vector<char> encode() const;
};


/*---------------------------------------------------------------------------*\
                        Class markersMessage Declaration
\*---------------------------------------------------------------------------*/

//- MARKERS (coupler -> fluid): the body's markers for the next window,
//  in the fluid's non-dimensional units
class markersMessage
{
public:

    //- Time steps of the window (at least 1)
    label windowSteps;

    //- Time stamp of the sender (informative)
    double time;

    //- Positions at the start of the window
    vectorField positions;

    //- Target (marker) velocities
    vectorField velocities;

    //- Marker volumes
    scalarField volumes;

    //- Active flags (0: eroded or switched off)
    labelList active;

    //- The fastest a marker may move along any axis [U0]: a plate a million
    //  times faster than the flow is a corrupt frame (and its forcing would
    //  overflow)
    static constexpr scalar maxSpeed = 1e6;

    //- Payload bytes of n markers: the counts and time, 3n + 3n + n float64, n int32
    static uint64_t payloadSize(uint64_t n);

    //- The most markers a payload of the protocol's largest size can hold
    static label maxCount();

    //- Unpack a payload. payloadError when its size is not that of the n it
    //  announces (checked before anything is allocated), n < 0, n > maxMarkers,
    //  no step, or a position, velocity, volume or time that is NaN or Inf
    static markersMessage decode
    (
        const std::vector<char>& payload,
        const label maxMarkers = labelMax
    );

    //- payloadError if a marker lies outside region, moves faster than
    //  maxSpeed along an axis, or has a volume below 0 or above maxVolume.
    //  Only compares (no arithmetic on the values: a huge one cannot overflow)
    void checkBounds(const boundBox& region, const scalar maxVolume) const;
};


/*---------------------------------------------------------------------------*\
                       Class markersReceiver Declaration
\*---------------------------------------------------------------------------*/

//- The fluid's receive of the next window's markers: MARKERS or STOP, nothing
//  else. It bounds the markers it accepts (and with them the payload its link
//  reads): at first by what the receiver can hold (the option: 8 markers per
//  mesh cell), from the first MARKERS with markers on by that window's count,
//  since the coupler's marker set keeps its size. Markers must lie in region,
//  be slower than markersMessage::maxSpeed along every axis and have volumes
//  from 0 to maxVolume. Anything else is refused through the link: ERROR to
//  the coupler, then a FatalError naming the frame.
class markersReceiver
{
    //- The most markers accepted
    label maxMarkers_;

    //- Where the bound comes from (for messages)
    std::string reason_;

    //- Where markers may lie (the option: the mesh's box grown by its size)
    boundBox region_;

    //- The largest volume of a marker (the option: the mesh's)
    scalar maxVolume_;

    //- A MARKERS frame has been received
    bool first_;

public:

    //- Accept at most maxMarkers markers (reason says why, for messages),
    //  inside region, of volumes up to maxVolume
    markersReceiver
    (
        const label maxMarkers,
        const std::string& reason,
        const boundBox& region = boundBox(point::uniform(-GREAT), point::uniform(GREAT)),
        const scalar maxVolume = GREAT
    );

    //- Bound the link's payloads by the markers accepted (before HELLO)
    void bound(couplerLink& link) const;

    //- Receive the next frame: true with the markers for MARKERS, false for
    //  STOP (an empty frame); any other frame is refused
    bool receive(couplerLink& link, markersMessage& markers);
};


/*---------------------------------------------------------------------------*\
                         Class forcesMessage Declaration
\*---------------------------------------------------------------------------*/

//- FORCES (fluid -> coupler): the window-averaged force of the fluid on each
//  marker, -F_l dV_l, per unit fluid density
class forcesMessage
{
public:

    //- Time steps in the window
    label steps;

    //- The fluid's last window (BYE follows)
    bool lastWindow;

    //- Time at the end of the window
    double time;

    //- Time the window covers
    double windowDuration;

    //- Sum of the marker forces
    vector total;

    //- Largest no-slip residual |U_l - U_target| in the window
    double residual;

    //- Window-mean drag of the fluid on the walls under the body (baseWalls)
    vector baseDrag;

    //- Force per marker
    vectorField forces;

    //- The payload
    std::vector<char> encode() const;
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace ibm
} // End namespace Foam

#endif

// ************************************************************************* //
