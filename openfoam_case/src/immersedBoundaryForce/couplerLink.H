/*---------------------------------------------------------------------------*\
  erosim: exchange with the Python coupler (see PROTOCOL.md in this folder)
-------------------------------------------------------------------------------
Class
    Foam::ibm::couplerLink

Description
    The fluid's end of erosim's versioned binary exchange protocol: frames with a
    24-byte header (magic "ERSM", version, kind, payload length) over a Unix domain
    socket (default) or over file buffers for file systems shared between machines.
    A frame carries its payload as bytes; the payloads (HELLO, MARKERS, FORCES) are
    packed and unpacked in couplerMessages.H. Used on the master rank only. Every
    fault (closed peer, timeout, wrong magic, wrong version, unknown kind, a payload
    longer than the receiver expects) ends the run with a FatalError that names the
    peer and the frame (its kind and its number among the frames received); an
    ERROR frame is sent first while the connection still works.

    Bounds on what a peer can make the fluid do:
      - a frame whose header announces more than maxPayload() bytes is refused
        before anything is allocated for it (setMaxPayload: the receiver knows
        how many markers it expects);
      - the timeout holds for a whole frame, header and payload together, so a
        peer that trickles bytes or announces more than it sends times out too.

    Dictionary (sub-dictionary "coupling" of the immersedBoundaryForce option):
    \verbatim
    transport   socket;             // socket | file
    address     "/tmp/erosim.sock"; // socket path (transport socket)
    directory   "exchange";         // frame folder (transport file)
    timeout     600;                // seconds to wait for the peer
    \endverbatim

SourceFiles
    couplerLink.C

\*---------------------------------------------------------------------------*/

#ifndef couplerLink_H
#define couplerLink_H

#include "dictionary.H"
#include "fileName.H"
#include "autoPtr.H"

#include <cstdint>
#include <string>
#include <vector>

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace ibm
{

//- Protocol version checked on every frame (PROTOCOL.md)
constexpr uint32_t protocolVersion = 3;

//- Message kinds (PROTOCOL.md)
enum messageKind : uint32_t
{
    HELLO = 1,
    MARKERS = 2,
    FORCES = 3,
    STOP = 4,
    ERROR = 5,
    BYE = 6,
    LOADS = 7,  // coupler <-> solid only: the fluid refuses them
    STATE = 8,
    SAVE = 9
};

//- Name of a message kind, for messages
const char* kindName(uint32_t kind);


/*---------------------------------------------------------------------------*\
                       Class couplerLink Declaration
\*---------------------------------------------------------------------------*/

class couplerLink
{
protected:

        //- Seconds to wait for the peer
        scalar timeout_;

        //- Frames sent and received (file transport numbering, messages)
        label nSent_, nReceived_;

        //- False once the peer is known to be gone
        bool usable_;

        //- Largest payload accepted [bytes], and what it is derived from
        uint64_t maxPayload_;
        std::string maxPayloadReason_;

        //- When the frame being received must be complete (steady clock, s)
        double deadline_;

        //- Seconds left before deadline_ (0 once it has passed)
        double timeLeft() const;

        //- Seconds spent waiting for the first bytes of received frames
        //  (their headers), since the last takeWaited()
        double waited_;

        virtual void writeFrame(const char* header, const std::vector<char>& payload) = 0;
        virtual void readExact(char* buf, size_t n, const char* what) = 0;
        virtual void beginFrame() {}
        virtual void endFrame() {}

public:

    couplerLink(scalar timeout);

    virtual ~couplerLink() = default;

    //- Select "socket" or "file" from the dictionary
    static autoPtr<couplerLink> New(const dictionary& dict);

    //- Send one frame
    void send(uint32_t kind, const std::vector<char>& payload);

    //- Receive one frame; FatalError on any fault. ERROR frames end the run.
    uint32_t receive(std::vector<char>& payload);

    //- Refuse, unread, frames announcing more than bytes of payload; reason
    //  says where the bound comes from (in the message of a refusal)
    void setMaxPayload(uint64_t bytes, const std::string& reason);

    //- The largest payload accepted [bytes]
    uint64_t maxPayload() const
    {
        return maxPayload_;
    }

    //- Seconds this end waited for the headers of the frames received since
    //  the last call (the peer busy or silent), and start counting again
    double takeWaited()
    {
        const double seconds = waited_;
        waited_ = 0;
        return seconds;
    }

    //- The frame last received, for messages: "frame N from the coupler"
    std::string lastFrame() const;

    //- Send an ERROR frame if possible, then FatalError with the message
    [[noreturn]] void fail(const std::string& message);

    virtual std::string describe() const = 0;
};


//- Unix domain socket client
class socketChannel
:
    public couplerLink
{
    int fd_;
    fileName address_;

    void writeFrame(const char* header, const std::vector<char>& payload) override;
    void readExact(char* buf, size_t n, const char* what) override;

public:

    socketChannel(const fileName& address, scalar timeout);
    ~socketChannel() override;
    std::string describe() const override;
};


//- File-buffer transport: one file per frame, written atomically
class fileChannel
:
    public couplerLink
{
    fileName dir_;
    std::vector<char> inbox_;
    size_t inPos_;

    void writeFrame(const char* header, const std::vector<char>& payload) override;
    void readExact(char* buf, size_t n, const char* what) override;
    void beginFrame() override;
    void endFrame() override;
    bool peerAlive() const;

public:

    fileChannel(const fileName& dir, scalar timeout);
    std::string describe() const override;
};


} // End namespace ibm
} // End namespace Foam

#endif

// ************************************************************************* //
