    <root BTCPP_format="4">
      <BehaviorTree>
        <Sequence>
          <NodeWithTestPointPorts input="1;2" output="{value}"/>
          <NodeWithIntPorts input="{value}" output="{result}"/>
        </Sequence>
      </BehaviorTree>
    </root>
  
