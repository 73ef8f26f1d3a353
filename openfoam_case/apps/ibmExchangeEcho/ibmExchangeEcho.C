/*---------------------------------------------------------------------------*\
  erosim: ibmExchangeEcho

Description
    The fluid's end of the exchange protocol without the fluid: connects like the
    immersedBoundaryForce option (HELLO), then answers every MARKERS frame with a
    FORCES frame of the same size, until STOP. Used by benchmarks/bench_ibm.py to
    time the exchange round trip of the project's two real implementations
    (couplerChannel.C and couplerMessages.C here, coupler/exchange/transport.py
    and protocol.py there) without a flow solve. The frames and payloads are
    those of the option itself: the same couplerChannel and message classes.

Usage
    ibmExchangeEcho <socket path> | -file <directory>
\*---------------------------------------------------------------------------*/

#include "couplerChannel.H"
#include "couplerMessages.H"
#include "dictionary.H"
#include "IOstreams.H"

using namespace Foam;

int main(int argc, char* argv[])
{
    if (argc < 2)
    {
        Info<< "usage: ibmExchangeEcho <socket path> | -file <directory>" << endl;
        return 1;
    }
    dictionary dict;
    if (std::string(argv[1]) == "-file" && argc > 2)
    {
        dict.add("transport", word("file"));
        dict.add("directory", fileName(argv[2]));
    }
    else
    {
        dict.add("transport", word("socket"));
        dict.add("address", fileName(argv[1]));
    }
    dict.add("timeout", 60.0);
    autoPtr<ibm::couplerChannel> channel(ibm::couplerChannel::New(dict));

    ibm::helloMessage hello;
    hello.role = ibm::helloMessage::roleFluid;
    hello.ranks = 1;
    hello.time = 0.0;
    hello.name = "ibmExchangeEcho";
    channel->send(ibm::HELLO, hello.encode());
    std::vector<char> payload;
    channel->receive(payload);

    label windows = 0;
    while (true)
    {
        const uint32_t kind = channel->receive(payload);
        if (kind == ibm::STOP)
        {
            break;
        }
        ibm::markersMessage markers(ibm::markersMessage::decode(payload));

        // Echo the velocities as forces
        ibm::forcesMessage forces;
        forces.steps = markers.windowSteps;
        forces.lastWindow = false;
        forces.time = markers.time;
        forces.windowDuration = 0.0;
        forces.total = sum(markers.velocities);
        forces.residual = 0.0;
        forces.forces.transfer(markers.velocities);
        channel->send(ibm::FORCES, forces.encode());
        ++windows;
    }
    channel->send(ibm::BYE, std::vector<char>());
    Info<< "ibmExchangeEcho: " << windows << " windows" << endl;
    return 0;
}
