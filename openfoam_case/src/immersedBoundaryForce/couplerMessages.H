/*---------------------------------------------------------------------------*\
  erosim: payloads of the exchange protocol's frames (see PROTOCOL.md here)
-------------------------------------------------------------------------------
Class
    Foam::ibm::payloadWriter
    Foam::ibm::payloadReader
    Foam::ibm::helloMessage
    Foam::ibm::markersMessage
    Foam::ibm::forcesMessage

Description
    The messages the fluid speaks, packed and unpacked exactly as PROTOCOL.md
    writes them down (and as coupler/exchange/protocol.py, the Python end, does):

      HELLO    fluid -> coupler   role, ranks, time, name      (helloMessage)
      MARKERS  coupler -> fluid   the markers of the next window (markersMessage)
      FORCES   fluid -> coupler   the window-mean marker forces  (forcesMessage)

    Each message is one small class for the one direction the fluid needs:
    encode() for what it sends, decode() for what it receives. A payload of the
    wrong size is a FatalError naming the message. couplerChannel carries the
    encoded bytes in frames; the immersedBoundaryForce option and the
    ibmExchangeEcho utility both use these classes, so there is one encoding.

SourceFiles
    couplerMessages.C

\*---------------------------------------------------------------------------*/

#ifndef couplerMessages_H
#define couplerMessages_H

#include "vectorField.H"
#include "scalarField.H"
#include "labelList.H"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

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

//- Unpacking of a payload; a short payload is a FatalError naming the message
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

    //- FatalError unless every byte was read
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

    //- Unpack a payload; FatalError on a wrong size, n < 0 or no step
    static markersMessage decode(const std::vector<char>& payload);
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
