/*---------------------------------------------------------------------------*\
  erosim: exchange with the Python coupler (see PROTOCOL.md in this folder)
-------------------------------------------------------------------------------
Class
    Foam::ibm::couplerChannel

Description
    The fluid's end of erosim's versioned binary exchange protocol: frames with a
    24-byte header (magic "ERSM", version, kind, payload length) over a Unix domain
    socket (default) or over file buffers for file systems shared between machines.
    A frame carries its payload as bytes; the payloads (HELLO, MARKERS, FORCES) are
    packed and unpacked in couplerMessages.H. Used on the master rank only. Every
    fault (closed peer, timeout, wrong magic, wrong version, bad size) ends the run
    with a FatalError that says what was received; an ERROR frame is sent first
    while the connection still works.

    Dictionary (sub-dictionary "coupling" of the immersedBoundaryForce option):
    \verbatim
    transport   socket;             // socket | file
    address     "/tmp/erosim.sock"; // socket path (transport socket)
    directory   "exchange";         // frame folder (transport file)
    timeout     600;                // seconds to wait for the peer
    \endverbatim

SourceFiles
    couplerChannel.C

\*---------------------------------------------------------------------------*/

#ifndef couplerChannel_H
#define couplerChannel_H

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
constexpr uint32_t protocolVersion = 2;

//- Message kinds (PROTOCOL.md)
enum messageKind : uint32_t
{
    HELLO = 1,
    MARKERS = 2,
    FORCES = 3,
    STOP = 4,
    ERROR = 5,
    BYE = 6
};

//- Name of a message kind, for messages
const char* kindName(uint32_t kind);


/*---------------------------------------------------------------------------*\
                       Class couplerChannel Declaration
\*---------------------------------------------------------------------------*/

class couplerChannel
{
protected:

        //- Seconds to wait for the peer
        scalar timeout_;

        //- Frames sent and received (file transport numbering, messages)
        label nSent_, nReceived_;

        //- False once the peer is known to be gone
        bool usable_;

        virtual void writeFrame(const char* header, const std::vector<char>& payload) = 0;
        virtual void readExact(char* buf, size_t n, const char* what) = 0;
        virtual void beginFrame() {}
        virtual void endFrame() {}

public:

    couplerChannel(scalar timeout);

    virtual ~couplerChannel() = default;

    //- Select "socket" or "file" from the dictionary
    static autoPtr<couplerChannel> New(const dictionary& dict);

    //- Send one frame
    void send(uint32_t kind, const std::vector<char>& payload);

    //- Receive one frame; FatalError on any fault. ERROR frames end the run.
    uint32_t receive(std::vector<char>& payload);

    //- Send an ERROR frame if possible, then FatalError with the message
    [[noreturn]] void fail(const std::string& message);

    virtual std::string describe() const = 0;
};


//- Unix domain socket client
class socketChannel
:
    public couplerChannel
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
    public couplerChannel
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
